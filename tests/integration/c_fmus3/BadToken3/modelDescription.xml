<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="BadToken3"
    instantiationToken="{4f6b8d0a-2c4e-4d5f-8a1b-9c3e5f7a9b47}"
    description="An instantiationToken that is not the binary's: instantiation fails (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="BadToken3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" unit="s"
        description="x = t, the FMU's time [s]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <InitialUnknown valueReference="1" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
