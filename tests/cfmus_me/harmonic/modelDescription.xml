<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="harmonic" guid="{a3f49b20-57c1-4e8d-b6a2-1c7e0d9f3603}"
    description="an undamped harmonic oscillator x'' = -w^2 x and its amplitude"
    generationTool="hand-written C (tests/cfmus_me)" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="harmonic" canGetAndSetFMUstate="true" canSerializeFMUstate="true"
      completedIntegratorStepNotNeeded="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" tolerance="1e-8"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact" description="position"><Real start="1" unit="m" nominal="1"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real derivative="1" unit="m/s"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="v" valueReference="2" causality="output" variability="continuous" initial="exact" description="velocity"><Real start="0" unit="m/s" nominal="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real derivative="3" unit="m/s2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="w" valueReference="4" causality="parameter" variability="fixed" description="angular frequency"><Real start="2" unit="rad/s"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="amplitude" valueReference="5" causality="output" variability="continuous" initial="calculated" description="sqrt(x^2 + (v/w)^2)"><Real unit="m"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="1"/>
      <Unknown index="3" dependencies="3"/>
      <Unknown index="6" dependencies="1 3"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies="1"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies="1 5"/>
      <Unknown index="6" dependencies="1 3 5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
