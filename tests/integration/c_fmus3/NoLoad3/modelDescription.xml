<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="NoLoad3"
    instantiationToken="{2e4a6c8b-0d1f-4b3a-9c5e-7f1a3b5d7e35}"
    description="A binary that does not load: it needs a symbol nothing defines (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="NoLoad3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" unit="s"
        description="x = adrc_missing_runtime(t) [s]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <InitialUnknown valueReference="1" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
