<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="events3" instantiationToken="{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e04}"
    description="integrate and fire: x += u h per step; x >= threshold asks for an event: level += 1, x -= threshold"
    generationTool="hand-written C (tests/cfmus3)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="events3" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="true"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.125"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" start="1"/>
    <Float64 name="threshold" valueReference="2" causality="parameter" variability="fixed" start="0.5"/>
    <Float64 name="x" valueReference="3" causality="output" variability="discrete" initial="exact" start="0" description="the integral of u since the last event"/>
    <Int32 name="level" valueReference="4" causality="output" variability="discrete" initial="exact" start="0" description="the number of events"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
