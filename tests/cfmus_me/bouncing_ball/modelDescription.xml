<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="bouncing_ball" guid="{5b1c6f3e-8a62-4c0d-9f7b-2e9d4a1b7c01}"
    description="a bouncing ball: h' = v, v' = -g, at h = 0: v := -e v (state event)"
    generationTool="hand-written C (tests/cfmus_me)" variableNamingConvention="structured" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="bouncing_ball" canGetAndSetFMUstate="true" canSerializeFMUstate="true"
      completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3.6" tolerance="1e-10"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="h" valueReference="0" causality="output" variability="continuous" initial="exact" description="height"><Real start="1" unit="m" nominal="1"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="der(h)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real derivative="1" unit="m/s"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="v" valueReference="2" causality="output" variability="continuous" initial="exact" description="velocity (up)"><Real start="0" unit="m/s" nominal="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real derivative="3" unit="m/s2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed" description="gravity"><Real start="9.81" unit="m/s2"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="e" valueReference="5" causality="parameter" variability="fixed" description="coefficient of restitution"><Real start="0.8" unit="1"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="v_min" valueReference="6" causality="parameter" variability="fixed" description="the ball rests after a bounce slower than this"><Real start="0.1" unit="m/s"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="bounces" valueReference="0" causality="output" variability="discrete" initial="exact" description="number of bounces so far"><Integer start="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="resting" valueReference="0" causality="local" variability="discrete" initial="exact"><Boolean start="false"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="1"/>
      <Unknown index="3" dependencies="3"/>
      <Unknown index="8" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
