<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="arrays3" instantiationToken="{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e02}"
    description="array ports sized by the structural parameter n: y = scale u, table = [u; y], sum = sum(y)"
    generationTool="hand-written C (tests/cfmus3)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="arrays3" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="3" min="1" max="8" description="length of u and y"/>
    <Float64 name="scale" valueReference="2" causality="parameter" variability="fixed" start="2"/>
    <Float64 name="u" valueReference="3" causality="input" start="1 2 3"><Dimension valueReference="1"/></Float64>
    <Float64 name="y" valueReference="4" causality="output" description="scale u"><Dimension valueReference="1"/></Float64>
    <Float64 name="table" valueReference="5" causality="output" description="[u; y]"><Dimension start="2"/><Dimension valueReference="1"/></Float64>
    <Float64 name="sum" valueReference="6" causality="output" description="sum of y"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies="3"/>
    <Output valueReference="5" dependencies="3"/>
    <Output valueReference="6" dependencies="3"/>
    <InitialUnknown valueReference="4" dependencies="2 3"/>
    <InitialUnknown valueReference="5" dependencies="2 3"/>
    <InitialUnknown valueReference="6" dependencies="2 3"/>
  </ModelStructure>
</fmiModelDescription>
