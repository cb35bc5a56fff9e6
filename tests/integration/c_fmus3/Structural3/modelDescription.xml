<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Structural3"
    instantiationToken="{5a7c9e1b-3d5f-4b6a-8c0e-2f4a6b8d0c1e}"
    description="An output array y whose size is the UInt64 structural parameter n, settable in Configuration Mode (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Structural3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="3" min="1" max="6"
        description="the size of y, 1 to 6, set in Configuration Mode [1, a count]"/>
    <Float64 name="gain" valueReference="2" causality="parameter" variability="tunable" unit="m" start="2"
        description="the slope of y over its index [m]"/>
    <Float64 name="u" valueReference="3" causality="input" variability="continuous" unit="m/s" start="0.5"
        description="the rate every element of y grows at [m/s]"/>
    <Float64 name="y" valueReference="4" causality="output" variability="continuous" unit="m"
        description="y[i] = gain * i + u * t, i = 1 .. n [m]">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="total" valueReference="5" causality="output" variability="continuous" unit="m"
        description="total = y[1] + ... + y[n] [m]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies="3"/>
    <Output valueReference="5" dependencies="3"/>
    <InitialUnknown valueReference="4" dependencies="3"/>
    <InitialUnknown valueReference="5" dependencies="3"/>
  </ModelStructure>
</fmiModelDescription>
