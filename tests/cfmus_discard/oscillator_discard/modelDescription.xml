<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="oscillator_discard" guid="{3f0b6a52-9d1e-4c07-a1f4-6b2d5e8c7a10}"
    description="one mass of a two-mass oscillator, m x'' = -k x - kc (x - x_in) - c x', exact over each step; discards any step longer than h_max"
    generationTool="hand-written C (tests/cfmus)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="oscillator_discard" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="fault_time" valueReference="0" causality="parameter" variability="fixed"><Real start="0" unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="x_in" valueReference="1" causality="input" variability="continuous" description="position of the other mass"><Real start="0" unit="m"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" initial="calculated" description="position"><Real unit="m"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="v" valueReference="3" causality="output" variability="continuous" initial="calculated" description="velocity"><Real unit="m/s"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="m" valueReference="4" causality="parameter" variability="fixed"><Real start="1" unit="kg"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="k" valueReference="5" causality="parameter" variability="fixed" description="spring to the wall"><Real start="1" unit="N/m"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="kc" valueReference="6" causality="parameter" variability="fixed" description="coupling spring"><Real start="1" unit="N/m"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="c" valueReference="7" causality="parameter" variability="fixed" description="damper to the wall"><Real start="0" unit="N.s/m"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="x0" valueReference="8" causality="parameter" variability="fixed"><Real start="0" unit="m"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="v0" valueReference="9" causality="parameter" variability="fixed"><Real start="0" unit="m/s"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="h_max" valueReference="10" causality="parameter" variability="fixed" description="longest step it completes; longer ones are discarded"><Real start="1e300" unit="s"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="fault_mode" valueReference="0" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="9"/>
      <Unknown index="4" dependencies="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
