<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="tolerance_probe" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f0a1}"
    description="Reports the arguments of fmi2SetupExperiment (tolerance, start and stop time, and whether each was defined) as outputs"
    generationTool="hand-written C (tests/cfmus)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="tolerance_probe" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1.5" stepSize="0.01" tolerance="1e-05"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="fault_time" valueReference="0" causality="parameter" variability="fixed"><Real unit="s" start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="tolerance" valueReference="1" causality="output" variability="discrete" initial="calculated"
        description="the tolerance argument of fmi2SetupExperiment (whatever toleranceDefined); -1 before the call"><Real/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="start_time" valueReference="2" causality="output" variability="discrete" initial="calculated"
        description="the startTime argument of fmi2SetupExperiment; -1 before the call"><Real unit="s"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="stop_time" valueReference="3" causality="output" variability="discrete" initial="calculated"
        description="the stopTime argument of fmi2SetupExperiment (whatever stopTimeDefined); -1 before the call"><Real unit="s"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="fault_mode" valueReference="0" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="tolerance_defined" valueReference="1" causality="output" variability="discrete" initial="calculated"
        description="1: toleranceDefined was fmi2True, 0: fmi2False, -1: fmi2SetupExperiment not called"><Integer/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="stop_time_defined" valueReference="2" causality="output" variability="discrete" initial="calculated"
        description="1: stopTimeDefined was fmi2True, 0: fmi2False, -1: fmi2SetupExperiment not called"><Integer/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
