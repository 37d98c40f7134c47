<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="threadlog" guid="{5b0f7d0e-4c1a-4a8e-9a51-8f3c2d6e7a10}"
    description="y = k u; its doStep logs from a thread of its own and joins it"
    generationTool="hand-written C (tests/cfmus)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="threadlog" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="fault_time" valueReference="0" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="k" valueReference="3" causality="parameter" variability="fixed"><Real start="2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="fault_mode" valueReference="0" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="2"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="2 4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
