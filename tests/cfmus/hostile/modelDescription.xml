<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="hostile" guid="{5f0c2a9e-6b1d-4c3e-9a77-0d1e2f3a4b5c}"
    description="der(x) = u, with injected crashes (segfault, hang, abort, exit, Inf) for the fault tests"
    generationTool="hand-written C (tests/cfmus)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="hostile" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="fault_time" valueReference="0" causality="parameter" variability="fixed" description="time of the injected fault or crash"><Real start="0" unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous" description="input rate"><Real start="1" unit="m/s"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="x" valueReference="2" causality="output" variability="continuous" initial="calculated" description="integral of u"><Real unit="m"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="x0" valueReference="3" causality="parameter" variability="fixed" description="x at the start time"><Real start="0" unit="m"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="fault_mode" valueReference="0" causality="parameter" variability="fixed" description="0 none, 1 error, 2 fatal, 3 discard, 4 terminate, 5 NaN"><Integer start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="step_count" valueReference="1" causality="output" variability="discrete" initial="calculated" description="number of steps taken"><Integer/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="crash_mode" valueReference="2" causality="parameter" variability="fixed" description="0 none, 1 segfault, 2 hang, 3 abort, 4 exit(3), 5 Inf output, 6 log from a thread of its own"><Integer start="0"/></ScalarVariable>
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
