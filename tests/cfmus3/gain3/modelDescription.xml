<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="gain3" instantiationToken="{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e01}"
    description="y = k u" generationTool="hand-written C (tests/cfmus3)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="gain3" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/><DisplayUnit name="mm" factor="1000"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="k" valueReference="1" causality="parameter" variability="fixed" start="2" description="gain"/>
    <Float64 name="u" valueReference="2" causality="input" start="0" unit="m"/>
    <Float64 name="y" valueReference="3" causality="output" unit="m" displayUnit="mm" description="k u"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="2"/>
    <InitialUnknown valueReference="3" dependencies="1 2"/>
  </ModelStructure>
</fmiModelDescription>
