<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Arrays3"
    instantiationToken="{8c4e810f-3df3-4a00-8276-176fa3c9ca03}"
    description="Arrays of every exchanged type through: y = k*u + v*t, m = transpose(n) + shift, e_out and c and r reversed (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Arrays3" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="false" canSerializeFMUState="false" providesDirectionalDerivatives="false"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <TypeDefinitions>
    <EnumerationType name="Mode">
      <Item name="low" value="1" description="low mode"/>
      <Item name="mid" value="2" description="middle mode"/>
      <Item name="high" value="3" description="high mode"/>
    </EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Float64 name="k" valueReference="1" causality="parameter" variability="tunable" unit="1" start="1 2 3"
        description="gain of each element of u [1]">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" unit="m" start="0.5 1.5 2.5"
        description="input array u [m]">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="v" valueReference="3" causality="input" variability="continuous" unit="m/s" start="0"
        description="drift rate added to every y as v*t [m/s]"/>
    <Float64 name="y" valueReference="4" causality="output" variability="continuous" unit="m"
        description="y[i] = k[i]*u[i] + v*t [m]">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="total" valueReference="5" causality="output" variability="continuous" unit="m"
        description="y[1] + y[2] + y[3] [m]"/>
    <Int32 name="shift" valueReference="6" causality="parameter" variability="tunable" start="10"
        description="added to every element of m [1, a count]"/>
    <Int32 name="n" valueReference="7" causality="input" variability="discrete" start="1 2 3 4"
        description="input matrix n, row-major [1, counts]">
      <Dimension start="2"/>
      <Dimension start="2"/>
    </Int32>
    <Int32 name="m" valueReference="8" causality="output" variability="discrete"
        description="m[i,j] = n[j,i] + shift [1, counts]">
      <Dimension start="2"/>
      <Dimension start="2"/>
    </Int32>
    <Int32 name="steps" valueReference="9" causality="output" variability="discrete"
        description="steps done since initialisation [1, a count]"/>
    <Enumeration name="e" valueReference="10" declaredType="Mode" causality="input" variability="discrete"
        start="1 3" description="input modes [1, Mode items]">
      <Dimension start="2"/>
    </Enumeration>
    <Enumeration name="e_out" valueReference="11" declaredType="Mode" causality="output" variability="discrete"
        description="e_out[i] = e[3 - i], e reversed [1, Mode items]">
      <Dimension start="2"/>
    </Enumeration>
    <Boolean name="b" valueReference="12" causality="input" variability="discrete" start="false true true"
        description="input flags [1, true/false]">
      <Dimension start="3"/>
    </Boolean>
    <Boolean name="c" valueReference="13" causality="output" variability="discrete"
        description="c[i] = not b[4 - i], b reversed and negated [1, true/false]">
      <Dimension start="3"/>
    </Boolean>
    <String name="suffix" valueReference="14" causality="parameter" variability="tunable"
        description="appended to each element of r [text]">
      <Start value="!"/>
    </String>
    <String name="s" valueReference="15" causality="input" variability="discrete"
        description="input texts [text]">
      <Dimension start="2"/>
      <Start value="a"/>
      <Start value="b"/>
    </String>
    <String name="r" valueReference="16" causality="output" variability="discrete"
        description="r[i] = s[3 - i] + suffix, s reversed with the suffix [text]">
      <Dimension start="2"/>
    </String>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies="2 3"/>
    <Output valueReference="5" dependencies="2 3"/>
    <Output valueReference="8" dependencies="7"/>
    <Output valueReference="9" dependencies=""/>
    <Output valueReference="11" dependencies="10"/>
    <Output valueReference="13" dependencies="12"/>
    <Output valueReference="16" dependencies="15"/>
    <InitialUnknown valueReference="4" dependencies="2 3"/>
    <InitialUnknown valueReference="5" dependencies="2 3"/>
    <InitialUnknown valueReference="8" dependencies="7"/>
    <InitialUnknown valueReference="9" dependencies=""/>
    <InitialUnknown valueReference="11" dependencies="10"/>
    <InitialUnknown valueReference="13" dependencies="12"/>
    <InitialUnknown valueReference="16" dependencies="15"/>
  </ModelStructure>
</fmiModelDescription>
