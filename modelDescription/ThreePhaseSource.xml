<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ThreePhaseSource"
  guid="@GUID@"
  description="Balanced three-phase voltage source A(t) cos(theta(t) + phase - k 2 pi/3), with an optional linear soft start of amplitude and frequency"
  generationTool="deltasigma-drive fmi-build"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="ThreePhaseSource"
    completedIntegratorStepNotNeeded="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>

  <CoSimulation
    modelIdentifier="ThreePhaseSource"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="1"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="Hz"><BaseUnit s="-1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors, each naming the variable: parameters outside their domain, illegal calls and arguments"/>
    <Category name="logInfo" description="Initialization details"/>
    <Category name="logCalls" description="Every FMI function call with its arguments, one line each (off under loggingOn alone: on only once fmi2SetDebugLogging/fmi3SetDebugLogging names it, or names no category)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="1e-4"/>

  <VendorAnnotations>
    <Tool name="deltasigma-drive">
      <Selector name="ZeroSequence" variable="zero_sequence">
        <Item name="none" value="0" description="The balanced cosines: v0 = 0"/>
        <Item name="min_max" value="1" description="v0 = -(max + min)/2 of the three phases: three carrier PWM legs make space-vector PWM"/>
        <Item name="third_harmonic" value="2" description="v0 = -A cos(3 theta_a)/6, the one-sixth third harmonic"/>
        <Item name="dpwm1" value="3" description="The phase of largest magnitude clamped to the rail (+-v_full_scale) of its sign for the 60 degrees around its peak: three carrier PWM legs make DPWM1"/>
      </Selector>
    </Tool>
    <Tool name="deltasigma-drive-fmi3">
      <!-- FMI 3.0 only (fmi-build writes these into the FMI 3.0 description; the FMI 2.0 one is the file without this Tool): -->
      <UInt64 name="samples_per_step" valueReference="9" causality="structuralParameter" variability="fixed" start="1" min="1" max="1000000" description="N: the block ports hold N values, element j for sub-interval j of the N equal sub-intervals of a step [t, t+h); set in Configuration Mode or in Instantiated"/>
      <Float64 name="sample_period" valueReference="10" causality="parameter" variability="fixed" description="h/N of the first step, used only with samples_per_step &gt; 1 (there it must be &gt; 0; with samples_per_step = 1 any value is accepted and unused): after initialization the blocks hold the first step's samples, at t_start + j sample_period; the first fmi3DoStep must have h = N sample_period" quantity="Time" unit="s" start="1e-5" min="0"/>
      <Float64 name="v_a_block" valueReference="11" causality="output" variability="continuous" description="Phase a voltage at the N sample times of the next step: after fmi3DoStep(t, h) at t + h + j h/N (after initialization at t_start + j sample_period)" quantity="Voltage" unit="V"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_b_block" valueReference="12" causality="output" variability="continuous" description="Phase b voltage at the N sample times of the next step: after fmi3DoStep(t, h) at t + h + j h/N (after initialization at t_start + j sample_period)" quantity="Voltage" unit="V"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_c_block" valueReference="13" causality="output" variability="continuous" description="Phase c voltage at the N sample times of the next step: after fmi3DoStep(t, h) at t + h + j h/N (after initialization at t_start + j sample_period)" quantity="Voltage" unit="V"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_ref_block" valueReference="14" causality="output" variability="continuous" description="Same as v_a_block" quantity="Voltage" unit="V"><Dimension variable="samples_per_step"/></Float64>
    </Tool>
  </VendorAnnotations>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="amplitude" valueReference="0" causality="parameter" variability="fixed" description="Peak phase voltage (after the soft start), at least 0"><Real quantity="Voltage" unit="V" start="192"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="frequency" valueReference="1" causality="parameter" variability="fixed" description="Electrical frequency (after the soft start), at least 0"><Real quantity="Frequency" unit="Hz" start="50"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="phase" valueReference="2" causality="parameter" variability="fixed" description="Angle of phase a at t_start"><Real quantity="Angle" unit="rad" displayUnit="deg" start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="ramp_time" valueReference="3" causality="parameter" variability="fixed" description="Amplitude and frequency ramp linearly from 0 over this time after t_start (0 = no soft start)"><Real quantity="Time" unit="s" start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="v_a" valueReference="4" causality="output" variability="continuous" description="Phase a voltage A cos(theta + phase), at the end of the step"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="v_b" valueReference="5" causality="output" variability="continuous" description="Phase b voltage A cos(theta + phase - 2 pi/3), at the end of the step"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="v_c" valueReference="6" causality="output" variability="continuous" description="Phase c voltage A cos(theta + phase - 4 pi/3), at the end of the step"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="v_ref" valueReference="7" causality="output" variability="continuous" description="Same as v_a, for a single-phase consumer (e.g. the DeltaSigmaModulator's v_ref)"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="zero_sequence" valueReference="15" causality="parameter" variability="fixed" description="The same v0(t) added to the three phases (the phase-to-phase voltages do not change; the linear range of a two-level inverter grows to 2/sqrt(3) v_full_scale): 0 = none, 1 = min_max (SVPWM), 2 = third_harmonic (one sixth), 3 = dpwm1 (60 degree clamping to the rail)"><Integer start="0" min="0" max="3"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="v_full_scale" valueReference="16" causality="parameter" variability="fixed" description="The inverter's rail: zero_sequence = dpwm1 clamps a phase to +-v_full_scale (&gt; 0; unused otherwise)"><Real quantity="Voltage" unit="V" start="320"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
