<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="integrator" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
    description="der(x) = u, integrated exactly over each step for the held input"
    generationTool="hand-written C (tests/cfmus)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="integrator" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="fault_time" valueReference="0" causality="parameter" variability="fixed" description="time of the injected fault"><Real start="0" unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous" description="input rate"><Real start="1" unit="m/s"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" initial="calculated" description="integral of u"><Real unit="m"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="x0" valueReference="3" causality="parameter" variability="fixed" description="x at the start time"><Real start="0" unit="m"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="fault_mode" valueReference="0" causality="parameter" variability="fixed" description="0 none, 1 error, 2 fatal, 3 discard, 4 terminate, 5 NaN"><Integer start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="step_count" valueReference="1" causality="output" variability="discrete" initial="calculated" description="number of steps taken"><Integer/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="4"/>
      <Unknown index="6" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
