<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Clocks3"
    instantiationToken="{1d3f5b7a-9c2e-4a6b-8d0f-3e5a7c9b1d24}"
    description="Scheduled Execution only: a count of the ticks of a periodic Clock (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <ScheduledExecution modelIdentifier="Clocks3"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Clock name="tick" valueReference="1" causality="input" variability="discrete" intervalVariability="constant"
        intervalDecimal="0.1" description="a periodic clock, every 0.1 s"/>
    <Int32 name="count" valueReference="2" causality="output" variability="discrete" clocks="1"
        description="ticks of tick so far [1, a count]"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
