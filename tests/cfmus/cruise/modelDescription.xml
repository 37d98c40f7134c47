<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="cruise" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f004}"
    description="speed controller: torque = torque_offset + kp (speed_setpoint - vehicle_speed) - kd shaft_speed"
    generationTool="hand-written C (tests/cfmus)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="cruise" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="N.s"><BaseUnit kg="1" m="1" s="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="fault_time" valueReference="0" causality="parameter" variability="fixed"><Real start="0" unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="shaft_speed" valueReference="1" causality="input" variability="continuous"><Real start="0" unit="rad/s"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="vehicle_speed" valueReference="2" causality="input" variability="continuous"><Real start="0" unit="m/s"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="torque" valueReference="3" causality="output" variability="continuous" initial="calculated"><Real unit="N.m"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="speed_setpoint" valueReference="4" causality="parameter" variability="fixed"><Real start="8" unit="m/s"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="kp" valueReference="5" causality="parameter" variability="fixed"><Real start="2000" unit="N.s"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="kd" valueReference="6" causality="parameter" variability="fixed"><Real start="0.5" unit="N.m.s/rad"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="torque_offset" valueReference="7" causality="parameter" variability="fixed"><Real start="116.92307692307692" unit="N.m"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="fault_mode" valueReference="0" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="2 3"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="2 3 5 6 7 8"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
