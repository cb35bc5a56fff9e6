<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Faulty"
  guid="{7d85a064-f4bf-4efe-8a3c-0cfb4d427930}"
  description="y = u until the fault fail_kind (1 Discard, 2 Error, 3 Fatal, 4 NaN, 5 Warning, 6 Pending; 0 none) in the step past fail_at (Faulty.c)"
  generationTool="adrc-cosim tests (hand-written C)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="Faulty"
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
    <!-- index 1 --><ScalarVariable name="fail_at" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="0.5" unit="s"/></ScalarVariable>
    <!-- index 2 --><ScalarVariable name="fail_kind" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="0 none, 1 Discard, 2 Error, 3 Fatal, 4 NaN output, 5 Warning, 6 Pending"><Integer start="0" min="0" max="6"/></ScalarVariable>
    <!-- index 3 --><ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <!-- index 4 --><ScalarVariable name="y" valueReference="3" causality="output" variability="continuous" initial="calculated" description="u (NaN after the fault of kind 4)"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="3"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="3"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
