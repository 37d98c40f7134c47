<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="bouncing_ball3" instantiationToken="{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e01}"
    description="a bouncing ball: h' = v, v' = -g, at h = 0: v := -e v (state event)"
    generationTool="hand-written C (tests/cfmus3_me)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="bouncing_ball3" canGetAndSetFMUState="true" canSerializeFMUState="true"
      needsCompletedIntegratorStep="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="1"/>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="3.6" tolerance="1e-10"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="h" valueReference="1" causality="output" variability="continuous" initial="exact" start="1" unit="m" nominal="1" description="height"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1" unit="m/s"/>
    <Float64 name="v" valueReference="3" causality="output" variability="continuous" initial="exact" start="0" unit="m/s" nominal="1" description="velocity (up)"/>
    <Float64 name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated" derivative="3" unit="m/s2"/>
    <Float64 name="g" valueReference="5" causality="parameter" variability="fixed" start="9.81" unit="m/s2" description="gravity"/>
    <Float64 name="e" valueReference="6" causality="parameter" variability="fixed" start="0.8" unit="1" description="coefficient of restitution"/>
    <Float64 name="v_min" valueReference="7" causality="parameter" variability="fixed" start="0.1" unit="m/s" description="the ball rests after a bounce slower than this"/>
    <Float64 name="z" valueReference="8" causality="local" variability="continuous" initial="calculated" unit="m" description="the event indicator: h, or 1 at rest"/>
    <Int32 name="bounces" valueReference="9" causality="output" variability="discrete" initial="exact" start="0" description="number of bounces so far"/>
    <Boolean name="resting" valueReference="10" causality="local" variability="discrete" initial="exact" start="false"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="1"/>
    <Output valueReference="3" dependencies="3"/>
    <Output valueReference="9" dependencies=""/>
    <ContinuousStateDerivative valueReference="2" dependencies="3"/>
    <ContinuousStateDerivative valueReference="4" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies="3"/>
    <InitialUnknown valueReference="4" dependencies="5"/>
    <EventIndicator valueReference="8" dependencies="1"/>
  </ModelStructure>
</fmiModelDescription>
