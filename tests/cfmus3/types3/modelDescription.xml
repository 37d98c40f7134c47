<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="types3" instantiationToken="{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e03}"
    description="a feedthrough of every FMI 3.0 type: y_type = u_type"
    generationTool="hand-written C (tests/cfmus3)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="types3" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <TypeDefinitions>
    <EnumerationType name="Mode">
      <Item name="off" value="0"/>
      <Item name="slow" value="1"/>
      <Item name="fast" value="2"/>
    </EnumerationType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.5"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float32 name="u_float32" valueReference="1" causality="input" start="1.5"/>
    <Float32 name="y_float32" valueReference="101" causality="output"/>
    <Float64 name="u_float64" valueReference="2" causality="input" start="-2.25"/>
    <Float64 name="y_float64" valueReference="102" causality="output"/>
    <Int8 name="u_int8" valueReference="3" causality="input" variability="discrete" start="-128"/>
    <Int8 name="y_int8" valueReference="103" causality="output" variability="discrete"/>
    <UInt8 name="u_uint8" valueReference="4" causality="input" variability="discrete" start="255"/>
    <UInt8 name="y_uint8" valueReference="104" causality="output" variability="discrete"/>
    <Int16 name="u_int16" valueReference="5" causality="input" variability="discrete" start="-32768"/>
    <Int16 name="y_int16" valueReference="105" causality="output" variability="discrete"/>
    <UInt16 name="u_uint16" valueReference="6" causality="input" variability="discrete" start="65535"/>
    <UInt16 name="y_uint16" valueReference="106" causality="output" variability="discrete"/>
    <Int32 name="u_int32" valueReference="7" causality="input" variability="discrete" start="-2147483648"/>
    <Int32 name="y_int32" valueReference="107" causality="output" variability="discrete"/>
    <UInt32 name="u_uint32" valueReference="8" causality="input" variability="discrete" start="4294967295"/>
    <UInt32 name="y_uint32" valueReference="108" causality="output" variability="discrete"/>
    <Int64 name="u_int64" valueReference="9" causality="input" variability="discrete" start="-9223372036854775808"/>
    <Int64 name="y_int64" valueReference="109" causality="output" variability="discrete"/>
    <UInt64 name="u_uint64" valueReference="10" causality="input" variability="discrete" start="18446744073709551615"/>
    <UInt64 name="y_uint64" valueReference="110" causality="output" variability="discrete"/>
    <Boolean name="u_boolean" valueReference="11" causality="input" variability="discrete" start="true"/>
    <Boolean name="y_boolean" valueReference="111" causality="output" variability="discrete"/>
    <String name="u_string" valueReference="12" causality="input" variability="discrete"><Start value="hello, FMI 3"/></String>
    <String name="y_string" valueReference="112" causality="output" variability="discrete"/>
    <Binary name="u_binary" valueReference="13" causality="input" variability="discrete"><Start value="0badc0de"/></Binary>
    <Binary name="y_binary" valueReference="113" causality="output" variability="discrete"/>
    <Enumeration name="u_enumeration" valueReference="14" causality="input" variability="discrete" declaredType="Mode" start="2"/>
    <Enumeration name="y_enumeration" valueReference="114" causality="output" variability="discrete" declaredType="Mode"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="101" dependencies="1"/>
    <Output valueReference="102" dependencies="2"/>
    <Output valueReference="103" dependencies="3"/>
    <Output valueReference="104" dependencies="4"/>
    <Output valueReference="105" dependencies="5"/>
    <Output valueReference="106" dependencies="6"/>
    <Output valueReference="107" dependencies="7"/>
    <Output valueReference="108" dependencies="8"/>
    <Output valueReference="109" dependencies="9"/>
    <Output valueReference="110" dependencies="10"/>
    <Output valueReference="111" dependencies="11"/>
    <Output valueReference="112" dependencies="12"/>
    <Output valueReference="113" dependencies="13"/>
    <Output valueReference="114" dependencies="14"/>
    <InitialUnknown valueReference="101" dependencies="1"/>
    <InitialUnknown valueReference="102" dependencies="2"/>
    <InitialUnknown valueReference="103" dependencies="3"/>
    <InitialUnknown valueReference="104" dependencies="4"/>
    <InitialUnknown valueReference="105" dependencies="5"/>
    <InitialUnknown valueReference="106" dependencies="6"/>
    <InitialUnknown valueReference="107" dependencies="7"/>
    <InitialUnknown valueReference="108" dependencies="8"/>
    <InitialUnknown valueReference="109" dependencies="9"/>
    <InitialUnknown valueReference="110" dependencies="10"/>
    <InitialUnknown valueReference="111" dependencies="11"/>
    <InitialUnknown valueReference="112" dependencies="12"/>
    <InitialUnknown valueReference="113" dependencies="13"/>
    <InitialUnknown valueReference="114" dependencies="14"/>
  </ModelStructure>
</fmiModelDescription>
