<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="harmonic3" instantiationToken="{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e02}"
    description="an undamped harmonic oscillator x'' = -w^2 x and its amplitude"
    generationTool="hand-written C (tests/cfmus3_me)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="harmonic3" canGetAndSetFMUState="true" canSerializeFMUState="true"
      needsCompletedIntegratorStep="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" tolerance="1e-8"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="exact" start="1" unit="m" nominal="1" description="position"/>
    <Float64 name="der(x)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1" unit="m/s"/>
    <Float64 name="v" valueReference="3" causality="output" variability="continuous" initial="exact" start="0" unit="m/s" nominal="1" description="velocity"/>
    <Float64 name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated" derivative="3" unit="m/s2"/>
    <Float64 name="w" valueReference="5" causality="parameter" variability="fixed" start="2" unit="rad/s" description="angular frequency"/>
    <Float64 name="amplitude" valueReference="6" causality="output" variability="continuous" initial="calculated" unit="m" description="sqrt(x^2 + (v/w)^2)"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="1"/>
    <Output valueReference="3" dependencies="3"/>
    <Output valueReference="6" dependencies="1 3"/>
    <ContinuousStateDerivative valueReference="2" dependencies="3"/>
    <ContinuousStateDerivative valueReference="4" dependencies="1"/>
    <InitialUnknown valueReference="2" dependencies="3"/>
    <InitialUnknown valueReference="4" dependencies="1 5"/>
    <InitialUnknown valueReference="6" dependencies="1 3 5"/>
  </ModelStructure>
</fmiModelDescription>
