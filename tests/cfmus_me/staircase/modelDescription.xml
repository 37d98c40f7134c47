<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="staircase" guid="{0e7d2c41-6b3a-4f58-a1c9-93d5e8f2b402}"
    description="time events: y = k dy on [k T, (k+1) T) (nextEventTime), x' = y"
    generationTool="hand-written C (tests/cfmus_me)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="staircase" canGetAndSetFMUstate="true" canSerializeFMUstate="true"
      completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-10"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact" description="integral of y"><Real start="0" unit="s" nominal="1"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real derivative="1" unit="1"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="y" valueReference="2" causality="output" variability="discrete" initial="calculated" description="the staircase, k dy"><Real unit="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="T" valueReference="3" causality="parameter" variability="fixed" description="period of the steps"><Real start="0.25" unit="s"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="dy" valueReference="4" causality="parameter" variability="fixed" description="height of a step"><Real start="1" unit="1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete" initial="calculated" description="k, the steps taken so far"><Integer/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="1"/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="4 5"/>
      <Unknown index="3" dependencies="4 5"/>
      <Unknown index="6" dependencies="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
