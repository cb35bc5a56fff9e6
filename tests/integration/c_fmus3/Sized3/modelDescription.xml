<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Sized3"
    instantiationToken="{9b2d4f6a-8c0e-4a1b-9d3f-5e7a9c1b3d5f}"
    description="An input array w whose size is the structural parameter n, total = sum(w) (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Sized3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="2"
        description="the size of w [1, a count]"/>
    <Float64 name="w" valueReference="2" causality="input" variability="continuous" unit="1" start="1 2"
        description="input array of n elements [1]">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="total" valueReference="3" causality="output" variability="continuous" unit="1"
        description="total = w[1] + ... + w[n] [1]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="2"/>
    <InitialUnknown valueReference="3" dependencies="2"/>
  </ModelStructure>
</fmiModelDescription>
