<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="staircase3" instantiationToken="{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e03}"
    description="time events: y = k dy on [k T, (k+1) T) (nextEventTime), x' = y"
    generationTool="hand-written C (tests/cfmus3_me)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="staircase3" canGetAndSetFMUState="true" canSerializeFMUState="true"
      needsCompletedIntegratorStep="false"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-10"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="exact" start="0" unit="s" nominal="1" description="integral of y"/>
    <Float64 name="der(x)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1" unit="1"/>
    <Float64 name="y" valueReference="3" causality="output" variability="discrete" initial="calculated" unit="1" description="the staircase, k dy"/>
    <Float64 name="T" valueReference="4" causality="parameter" variability="fixed" start="0.25" unit="s" description="period of the steps"/>
    <Float64 name="dy" valueReference="5" causality="parameter" variability="fixed" start="1" unit="1" description="height of a step"/>
    <Int32 name="steps" valueReference="6" causality="output" variability="discrete" initial="calculated" description="k, the steps taken so far"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="1"/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <ContinuousStateDerivative valueReference="2" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies="4 5"/>
    <InitialUnknown valueReference="3" dependencies="4 5"/>
    <InitialUnknown valueReference="6" dependencies="4"/>
  </ModelStructure>
</fmiModelDescription>
