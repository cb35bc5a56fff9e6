<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Counter"
  guid="{973edf6f-d5fc-40ec-9e8e-ad3dd0c5e83c}"
  description="Counts its steps: n = start_n + steps, even, t = time (Counter.c)"
  generationTool="adrc-cosim tests (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="Counter"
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
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="debug messages (only with logging on)"/>
    <Category name="logStatusWarning"/>
    <Category name="logStatusDiscard"/>
    <Category name="logStatusError"/>
    <Category name="logStatusFatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <!-- index 1 --><ScalarVariable name="start_n" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="n" valueReference="1" causality="output" variability="discrete" initial="calculated" description="start_n + steps done"><Integer/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="even" valueReference="2" causality="output" variability="discrete" initial="calculated" description="n is even"><Boolean/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="t" valueReference="3" causality="output" variability="continuous" initial="calculated" description="communication point reached"><Real unit="s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="3" dependencies="1"/>
      <Unknown index="4" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
