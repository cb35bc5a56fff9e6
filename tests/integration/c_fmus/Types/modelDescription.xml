<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Types"
  guid="{4d69fc2f-f6e8-4ade-9089-cd36e1374eb3}"
  description="Every FMI 2.0 type as parameter, input and output; trivial equations (Types.c)"
  generationTool="adrc-cosim tests (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="Types"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Position"><Real quantity="Length" unit="m"/></SimpleType>
    <SimpleType name="Velocity"><Real quantity="Velocity" unit="m/s"/></SimpleType>
    <SimpleType name="Mode">
      <Enumeration>
        <Item name="off" value="1"/>
        <Item name="slow" value="2"/>
        <Item name="fast" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="debug messages (only with logging on)"/>
    <Category name="logStatusWarning"/>
    <Category name="logStatusDiscard"/>
    <Category name="logStatusError"/>
    <Category name="logStatusFatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="gain" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="2" unit="1/s"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="offset_i" valueReference="1" causality="parameter" variability="tunable" initial="exact"><Integer start="10"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="flag_p" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Boolean start="true"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="label" valueReference="3" causality="parameter" variability="fixed" initial="exact"><String start="types"/></ScalarVariable>
    <!-- index 5 --><ScalarVariable name="mode_p" valueReference="4" causality="parameter" variability="tunable" initial="exact"><Enumeration declaredType="Mode" start="2"/></ScalarVariable>
    <!-- index 6 --><ScalarVariable name="u" valueReference="5" causality="input" variability="continuous"><Real declaredType="Position" start="1.25"/></ScalarVariable>
    <!-- index 7 --><ScalarVariable name="k" valueReference="6" causality="input" variability="discrete"><Integer start="3"/></ScalarVariable>
    <!-- index 8 --><ScalarVariable name="b" valueReference="7" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <!-- index 9 --><ScalarVariable name="s" valueReference="8" causality="input" variability="discrete"><String start="abc"/></ScalarVariable>
    <!-- index 10 --><ScalarVariable name="m" valueReference="9" causality="input" variability="discrete"><Enumeration declaredType="Mode" start="3"/></ScalarVariable>
    <!-- index 11 --><ScalarVariable name="y" valueReference="10" causality="output" variability="continuous" initial="calculated" description="gain*u"><Real declaredType="Velocity"/></ScalarVariable>
    <!-- index 12 --><ScalarVariable name="count" valueReference="11" causality="output" variability="discrete" initial="calculated" description="steps done + offset_i"><Integer/></ScalarVariable>
    <!-- index 13 --><ScalarVariable name="k_out" valueReference="12" causality="output" variability="discrete" initial="calculated" description="k + 1"><Integer/></ScalarVariable>
    <!-- index 14 --><ScalarVariable name="b_out" valueReference="13" causality="output" variability="discrete" initial="calculated" description="not b"><Boolean/></ScalarVariable>
    <!-- index 15 --><ScalarVariable name="s_len" valueReference="14" causality="output" variability="discrete" initial="calculated" description="strlen(s)"><Integer/></ScalarVariable>
    <!-- index 16 --><ScalarVariable name="m_out" valueReference="15" causality="output" variability="discrete" initial="calculated" description="m"><Enumeration declaredType="Mode"/></ScalarVariable>
    <!-- index 17 --><ScalarVariable name="toggle" valueReference="16" causality="output" variability="discrete" initial="calculated" description="false at start, flips at every step"><Boolean/></ScalarVariable>
    <!-- index 18 --><ScalarVariable name="y_int" valueReference="17" causality="output" variability="discrete" initial="calculated" description="floor(y)"><Integer/></ScalarVariable>
    <!-- index 19 --><ScalarVariable name="s_out" valueReference="18" causality="output" variability="discrete" initial="calculated" description="s + '#' + steps done"><String/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="11" dependencies="6"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies="7"/>
      <Unknown index="14" dependencies="8"/>
      <Unknown index="15" dependencies="9"/>
      <Unknown index="16" dependencies="10"/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies="6"/>
      <Unknown index="19" dependencies="9"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="11" dependencies="1 6"/>
      <Unknown index="12" dependencies="2"/>
      <Unknown index="13" dependencies="7"/>
      <Unknown index="14" dependencies="8"/>
      <Unknown index="15" dependencies="9"/>
      <Unknown index="16" dependencies="10"/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies="1 6"/>
      <Unknown index="19" dependencies="9"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
