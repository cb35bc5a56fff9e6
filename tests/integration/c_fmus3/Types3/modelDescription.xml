<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Types3"
    instantiationToken="{3c1e7a52-6b0d-4f89-a2c4-7d5e9f1b0a63}"
    description="A parameter, an input and an output of each of Float32, Int8 to UInt64 and Binary (tests/integration/c_fmus3/README.md)"
    generationTool="adrc-cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Types3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
        description="simulation time [s]"/>
    <Float32 name="p_f32" valueReference="1" causality="parameter" variability="tunable" unit="1" start="1.5"
        description="parameter Float32 [1]"/>
    <Int8 name="p_i8" valueReference="2" causality="parameter" variability="tunable" start="-100"
        description="parameter Int8 [1, a count]"/>
    <UInt8 name="p_u8" valueReference="3" causality="parameter" variability="tunable" start="200"
        description="parameter UInt8 [1, a count]"/>
    <Int16 name="p_i16" valueReference="4" causality="parameter" variability="tunable" start="-30000"
        description="parameter Int16 [1, a count]"/>
    <UInt16 name="p_u16" valueReference="5" causality="parameter" variability="tunable" start="65000"
        description="parameter UInt16 [1, a count]"/>
    <Int32 name="p_i32" valueReference="6" causality="parameter" variability="tunable" start="-2000000000"
        description="parameter Int32 [1, a count]"/>
    <UInt32 name="p_u32" valueReference="7" causality="parameter" variability="tunable" start="4000000000"
        description="parameter UInt32 [1, a count]"/>
    <Int64 name="p_i64" valueReference="8" causality="parameter" variability="tunable" start="9007199254740993"
        description="parameter Int64 [1, a count]"/>
    <UInt64 name="p_u64" valueReference="9" causality="parameter" variability="tunable" start="18446744073709551557"
        description="parameter UInt64 [1, a count]"/>
    <Binary name="p_bin" valueReference="10" causality="parameter" variability="tunable" description="parameter Binary [bytes]">
      <Start value="c0ffee"/>
    </Binary>
    <Float32 name="u_f32" valueReference="11" causality="input" variability="continuous" unit="1" start="0.1"
        description="input Float32 [1]"/>
    <Int8 name="u_i8" valueReference="12" causality="input" variability="discrete" start="20"
        description="input Int8 [1, a count]"/>
    <UInt8 name="u_u8" valueReference="13" causality="input" variability="discrete" start="50"
        description="input UInt8 [1, a count]"/>
    <Int16 name="u_i16" valueReference="14" causality="input" variability="discrete" start="1000"
        description="input Int16 [1, a count]"/>
    <UInt16 name="u_u16" valueReference="15" causality="input" variability="discrete" start="500"
        description="input UInt16 [1, a count]"/>
    <Int32 name="u_i32" valueReference="16" causality="input" variability="discrete" start="7"
        description="input Int32 [1, a count]"/>
    <UInt32 name="u_u32" valueReference="17" causality="input" variability="discrete" start="294967290"
        description="input UInt32 [1, a count]"/>
    <Int64 name="u_i64" valueReference="18" causality="input" variability="discrete" start="0"
        description="input Int64 [1, a count]"/>
    <UInt64 name="u_u64" valueReference="19" causality="input" variability="discrete" start="2"
        description="input UInt64 [1, a count]"/>
    <Binary name="u_bin" valueReference="20" causality="input" variability="discrete" description="input Binary [bytes]">
      <Start value="00ff"/>
    </Binary>
    <Float32 name="y_f32" valueReference="21" causality="output" variability="continuous" unit="1"
        description="y_f32 = p_f32 * u_f32 + t [1]"/>
    <Int8 name="y_i8" valueReference="22" causality="output" variability="discrete"
        description="y_i8 = u_i8 + p_i8 + steps, wrapping [1, a count]"/>
    <UInt8 name="y_u8" valueReference="23" causality="output" variability="discrete"
        description="y_u8 = u_u8 + p_u8 + steps, wrapping [1, a count]"/>
    <Int16 name="y_i16" valueReference="24" causality="output" variability="discrete"
        description="y_i16 = u_i16 + p_i16 + steps, wrapping [1, a count]"/>
    <UInt16 name="y_u16" valueReference="25" causality="output" variability="discrete"
        description="y_u16 = u_u16 + p_u16 + steps, wrapping [1, a count]"/>
    <Int32 name="y_i32" valueReference="26" causality="output" variability="discrete"
        description="y_i32 = u_i32 + p_i32 + steps, wrapping [1, a count]"/>
    <UInt32 name="y_u32" valueReference="27" causality="output" variability="discrete"
        description="y_u32 = u_u32 + p_u32 + steps, wrapping [1, a count]"/>
    <Int64 name="y_i64" valueReference="28" causality="output" variability="discrete"
        description="y_i64 = u_i64 + p_i64 + steps, wrapping [1, a count]"/>
    <UInt64 name="y_u64" valueReference="29" causality="output" variability="discrete"
        description="y_u64 = u_u64 + p_u64 + steps, wrapping [1, a count]"/>
    <Binary name="y_bin" valueReference="30" causality="output" variability="discrete"
        description="y_bin = p_bin, u_bin and steps mod 256, one after the other [bytes]"/>
    <Clock name="tick" valueReference="31" causality="input" variability="discrete" intervalVariability="triggered"
        description="an input Clock, never used by the model (Clocks need event mode, which the FMU does not offer)"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="21" dependencies="11"/>
    <Output valueReference="22" dependencies="12"/>
    <Output valueReference="23" dependencies="13"/>
    <Output valueReference="24" dependencies="14"/>
    <Output valueReference="25" dependencies="15"/>
    <Output valueReference="26" dependencies="16"/>
    <Output valueReference="27" dependencies="17"/>
    <Output valueReference="28" dependencies="18"/>
    <Output valueReference="29" dependencies="19"/>
    <Output valueReference="30" dependencies="20"/>
    <InitialUnknown valueReference="21" dependencies="11"/>
    <InitialUnknown valueReference="22" dependencies="12"/>
    <InitialUnknown valueReference="23" dependencies="13"/>
    <InitialUnknown valueReference="24" dependencies="14"/>
    <InitialUnknown valueReference="25" dependencies="15"/>
    <InitialUnknown valueReference="26" dependencies="16"/>
    <InitialUnknown valueReference="27" dependencies="17"/>
    <InitialUnknown valueReference="28" dependencies="18"/>
    <InitialUnknown valueReference="29" dependencies="19"/>
    <InitialUnknown valueReference="30" dependencies="20"/>
  </ModelStructure>
</fmiModelDescription>
