<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="EarlyStop3"
    instantiationToken="{7e2b4d6f-1a3c-4e5b-9f7a-0c2e4a6b8d13}"
    description="Ends the simulation inside a step at stop_at: terminateSimulation with lastSuccessfulTime = stop_at (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="EarlyStop3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Float64 name="stop_at" valueReference="1" causality="parameter" variability="fixed" unit="s" start="0.25"
        description="the time the FMU ends the simulation at [s]"/>
    <Float64 name="x" valueReference="2" causality="output" variability="continuous" unit="s"
        description="x = t, the FMU's time [s]"/>
    <Int32 name="steps" valueReference="3" causality="output" variability="discrete"
        description="steps done since initialisation [1, a count]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies=""/>
    <InitialUnknown valueReference="3" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
