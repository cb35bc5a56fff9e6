<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Terminator3"
    instantiationToken="{0f9a6f2e-54b1-4c4c-9d0e-3b8f2a7c1d11}"
    description="Ends the simulation with terminateSimulation after stop_after steps (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Terminator3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Int32 name="stop_after" valueReference="1" causality="parameter" variability="fixed" start="3"
        description="the step that ends the simulation (terminateSimulation) [1, a count]"/>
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
