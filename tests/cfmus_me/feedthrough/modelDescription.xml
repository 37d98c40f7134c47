<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="feedthrough" guid="{c81e5a07-2d94-4b6f-8e3a-5f0b7c6d1e04}"
    description="direct feedthrough y = k u and the integral x' = u"
    generationTool="hand-written C (tests/cfmus_me)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="feedthrough" canGetAndSetFMUstate="true" canSerializeFMUstate="true"
      completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m.s"><BaseUnit m="1" s="1"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-10"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input"><Real start="0" unit="m"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="k u"><Real unit="m"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" initial="exact" description="integral of u"><Real start="0" unit="m.s" nominal="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(x)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real derivative="3" unit="m"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="k" valueReference="4" causality="parameter" variability="fixed" description="gain"><Real start="2" unit="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="3" dependencies="3"/>
    </Outputs>
    <Derivatives>
      <Unknown index="4" dependencies="1" dependenciesKind="dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 5"/>
      <Unknown index="4" dependencies="1"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
