<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Warner3"
    instantiationToken="{5d7c3b1a-2e4f-4a6b-8c9d-0e1f2a3b4c5d}"
    description="Returns fmi3Warning from the step warn_at, y = 2 u (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Warner3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Int32 name="warn_at" valueReference="1" causality="parameter" variability="fixed" start="2"
        description="the step that returns fmi3Warning [1, a count]"/>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" unit="1" start="1"
        description="input u [1]"/>
    <Float64 name="y" valueReference="3" causality="output" variability="continuous" unit="1"
        description="y = 2 u [1]"/>
    <Int32 name="steps" valueReference="4" causality="output" variability="discrete"
        description="steps done since initialisation [1, a count]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="2"/>
    <Output valueReference="4" dependencies=""/>
    <InitialUnknown valueReference="3" dependencies="2"/>
    <InitialUnknown valueReference="4" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
