<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="VectorDeltaSigmaModulator"
  guid="@GUID@"
  description="Three-phase vector delta-sigma modulator: the two-level inverter's three legs as one quantizer of 8 switching states in the alpha-beta plane, with the noise transfer function designed at initialization as the per-leg DeltaSigmaModulator does (DELSIG, motor-aware FIR, custom), an optional switching penalty and look-ahead"
  generationTool="deltasigma-drive fmi-build"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="VectorDeltaSigmaModulator"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="H"><BaseUnit kg="1" m="2" s="-2" A="-2"/></Unit>
    <Unit name="Hz"><BaseUnit s="-1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="1"><BaseUnit/><DisplayUnit name="%" factor="100"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusWarning" description="Warnings: the overload (once), a delsig design above h_inf (with its peak gain), design_slip set between steps where the design does not use it"/>
    <Category name="logStatusError" description="Errors, each naming the variable: parameters outside their domain, infeasible designs, refused steps, illegal calls and arguments"/>
    <Category name="logInfo" description="The NTF designed at initialization (coefficients, peak gain, overload bound) and each re-design (method, design time, the tick it takes over)"/>
    <Category name="logCalls" description="Every FMI function call with its arguments, one line each (off under loggingOn alone: on only once fmi2SetDebugLogging/fmi3SetDebugLogging names it, or names no category)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="1e-5"/>

  <VendorAnnotations>
    <Tool name="deltasigma-drive">
      <Selector name="NtfDesign" variable="ntf_design">
        <Item name="delsig" value="1" description="DELSIG synthesizeNTF(order, osr, opt, h_inf, 0)"/>
        <Item name="motor_fir" value="2" description="FIR NTF of order fir_order minimizing the motor current noise at design_slip, peak gain h_inf (convex program, certified optimal)"/>
        <Item name="custom" value="3" description="Coefficients or zeros/poles given in ntf_custom"/>
      </Selector>
    </Tool>
    <Tool name="deltasigma-drive-fmi3">
      <!-- FMI 3.0 only (fmi-build writes these into the FMI 3.0 description; the FMI 2.0 one is the file without this Tool): -->
      <UInt64 name="samples_per_step" valueReference="63" causality="structuralParameter" variability="fixed" start="1" min="1" max="1000000" description="N: the block ports hold N values, element j for tick j of a step; with N &gt; 1 a step must be exactly N ticks, h = N/fs, starting on a tick; set in Configuration Mode or in Instantiated"/>
      <Float64 name="v_a_ref_block" valueReference="64" causality="input" variability="continuous" replaces="v_a_ref" description="Reference voltage of leg a at each tick of the step (replaces v_a_ref: with samples_per_step = 1 they are one value, with more v_a_ref cannot be set)" quantity="Voltage" unit="V" start="0"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_b_ref_block" valueReference="65" causality="input" variability="continuous" replaces="v_b_ref" description="Reference voltage of leg b at each tick of the step (replaces v_b_ref: with samples_per_step = 1 they are one value, with more v_b_ref cannot be set)" quantity="Voltage" unit="V" start="0"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_c_ref_block" valueReference="66" causality="input" variability="continuous" replaces="v_c_ref" description="Reference voltage of leg c at each tick of the step (replaces v_c_ref: with samples_per_step = 1 they are one value, with more v_c_ref cannot be set)" quantity="Voltage" unit="V" start="0"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_a_block" valueReference="67" causality="output" variability="continuous" description="Voltage of leg a after each tick of the step (with samples_per_step = 1: the average over the step, v_a_avg)" quantity="Voltage" unit="V"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_b_block" valueReference="68" causality="output" variability="continuous" description="Voltage of leg b after each tick of the step (with samples_per_step = 1: the average over the step, v_b_avg)" quantity="Voltage" unit="V"><Dimension variable="samples_per_step"/></Float64>
      <Float64 name="v_c_block" valueReference="69" causality="output" variability="continuous" description="Voltage of leg c after each tick of the step (with samples_per_step = 1: the average over the step, v_c_avg)" quantity="Voltage" unit="V"><Dimension variable="samples_per_step"/></Float64>
    </Tool>
  </VendorAnnotations>

    <ModelVariables>
    <!-- 1 --><ScalarVariable name="fs" valueReference="0" causality="parameter" variability="fixed" description="Modulator clock; ticks at t_start + k/fs (domain: 0 &lt; fs &lt;= 1e10)"><Real quantity="Frequency" unit="Hz" start="100000" max="1e10"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="v_full_scale" valueReference="1" causality="parameter" variability="tunable" description="Each leg switches between +v_full_scale and -v_full_scale (domain: &gt; 0); tunable (DC-link sag): set between steps, the levels (v_a, v_b, v_c at once) and the input scaling follow from the next tick, the loop's error memory is kept in units of the rail (so y_peak, the overload bound and the switching history carry over); the averages keep the last step's"><Real quantity="Voltage" unit="V" start="320"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="ntf_design" valueReference="3" causality="parameter" variability="fixed" description="Which NTF: 1 = delsig (DELSIG synthesizeNTF), 2 = motor_fir (motor-aware FIR NTF), 3 = custom (ntf_custom)"><Integer start="1" min="1" max="3"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="order" valueReference="4" causality="parameter" variability="fixed" description="DELSIG NTF order (1..8); order 1 with h_inf = 2 is 1 - 1/z, the hexagon integrator"><Integer start="1" min="1" max="8"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="osr" valueReference="5" causality="parameter" variability="fixed" description="DELSIG over-sampling ratio (domain: &gt;= 1; below, the signal band would pass fs/2); an OSR too low for the order and opt is refused naming osr"><Real start="1000" min="1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="opt" valueReference="6" causality="parameter" variability="fixed" description="DELSIG zero optimization flag 0..3"><Integer start="3" min="0" max="3"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="h_inf" valueReference="7" causality="parameter" variability="fixed" description="Maximum NTF gain (Lee criterion), both designs (domain: &gt; 1; 2 with order 1 gives the hexagon integrator 1 - 1/z); every delivered NTF is checked against it (relative tolerance 1e-5): motor_fir designs meet it or are refused, a delsig design that DELSIG's algorithm itself returns above it is delivered with fmi2Warning naming h_inf and the peak, a custom NTF above it likewise"><Real start="2"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="fir_order" valueReference="8" causality="parameter" variability="fixed" description="Order of the motor-aware FIR NTF (1..64)"><Integer start="8" min="1" max="64"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="design_slip" valueReference="9" causality="parameter" variability="tunable" description="Slip at which the motor admittance weights the FIR design (domain: 0 &lt; design_slip &lt;= 1); set between steps, the FIR NTF is re-designed before the next tick (error memory kept; a failed re-design returns fmi2Error and the old NTF stays; with another ntf_design it has no effect and the set returns fmi2Warning)"><Real quantity="Slip" unit="1" displayUnit="%" start="0.2" max="1"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="motor_Rs" valueReference="10" causality="parameter" variability="fixed" description="Stator resistance of the motor (as the motor FMU's Rs), used by the motor_fir design (domain: &gt; 0)"><Real quantity="Resistance" unit="Ohm" start="17.7"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="motor_Rr" valueReference="11" causality="parameter" variability="fixed" description="Rotor resistance of the motor (as Rr) (domain: &gt; 0)"><Real quantity="Resistance" unit="Ohm" start="13.8"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="motor_Ls" valueReference="12" causality="parameter" variability="fixed" description="Total three-phase stator inductance of the motor (as Ls) (domain: &gt; 0)"><Real quantity="Inductance" unit="H" start="0.4592"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="motor_Lr" valueReference="13" causality="parameter" variability="fixed" description="Total three-phase rotor inductance of the motor (as Lr) (domain: &gt; 0)"><Real quantity="Inductance" unit="H" start="0.457"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="motor_Lm" valueReference="14" causality="parameter" variability="fixed" description="Magnetizing inductance of the motor (as Lm; domain: &gt; 0 and Lm^2 &lt; Ls*Lr)"><Real quantity="Inductance" unit="H" start="0.4425"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="ntf_custom" valueReference="15" causality="parameter" variability="fixed" description="For ntf_design=custom: JSON {&quot;b&quot;:[...],&quot;a&quot;:[...]} or {&quot;zeros&quot;:[[re,im],...],&quot;poles&quot;:[[re,im],...]}, exactly one of the two forms, no other keys, numbers only; poles inside the unit circle"><String start=""/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="dither" valueReference="16" causality="parameter" variability="fixed" description="RMS of Gaussian dither on each of alpha and beta of the quantizer input, in units of v_full_scale (domain: &gt;= 0)"><Real start="0" min="0"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="seed" valueReference="17" causality="parameter" variability="fixed" description="Dither seed"><Integer start="1"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="eval_frequency" valueReference="20" causality="parameter" variability="fixed" description="Signal frequency of the band zero (domain: 0 &lt;= eval_frequency &lt; fs/2); 1/eval_frequency is the window of switching_rate_recent"><Real quantity="Frequency" unit="Hz" start="50" min="0"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="ntf" valueReference="21" causality="calculatedParameter" variability="fixed" description="Designed NTF as JSON: b, a in powers of 1/z (b[0]=a[0]=1), zeros, poles"><String/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="ntf_peak_gain" valueReference="22" causality="calculatedParameter" variability="fixed" description="max over frequency of abs(NTF)"><Real/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="fir_band_zero" valueReference="34" causality="parameter" variability="fixed" description="motor_fir only (with another ntf_design it has no effect): constrain the NTF to a zero pair at the signal frequency, NTF(exp(j 2 pi eval_frequency/fs)) = 0 (still minimum noise, certified)"><Boolean start="false"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="switching_penalty" valueReference="40" causality="parameter" variability="tunable" description="lambda: the quantizer minimizes abs(y - V_s)^2 + lambda*abs(V_active)^2*T(s_prev, s), T = legs that change, in units of v_full_scale (domain: finite, &gt;= 0); tunable: set between steps, in force from the next tick"><Real start="0" min="0"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="lookahead" valueReference="41" causality="parameter" variability="fixed" description="D: 0 = the nearest vector; D &gt; 0 = the first state of the sequence of D + 1 states of least summed cost on the loop's predicted y (the reference held) (0..4)"><Integer start="0" min="0" max="4"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="v_a_ref" valueReference="42" causality="input" variability="continuous" description="Reference voltage of leg a, held over the step"><Real quantity="Voltage" unit="V" start="0"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="v_b_ref" valueReference="43" causality="input" variability="continuous" description="Reference voltage of leg b, held over the step"><Real quantity="Voltage" unit="V" start="0"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="v_c_ref" valueReference="44" causality="input" variability="continuous" description="Reference voltage of leg c, held over the step (the references' common mode has no effect: only their Clarke transform is modulated)"><Real quantity="Voltage" unit="V" start="0"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="v_a" valueReference="45" causality="output" variability="discrete" description="Voltage of leg a after the last tick in the step (+-v_full_scale); before any tick, the state the quantizer gives the initial references"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="v_b" valueReference="46" causality="output" variability="discrete" description="Voltage of leg b after the last tick in the step"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="v_c" valueReference="47" causality="output" variability="discrete" description="Voltage of leg c after the last tick in the step"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="v_a_avg" valueReference="48" causality="output" variability="discrete" description="Exact time average of the voltage of leg a over the last step (each state holds from its tick to the next)"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="v_b_avg" valueReference="49" causality="output" variability="discrete" description="Exact time average of the voltage of leg b over the last step"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="v_c_avg" valueReference="50" causality="output" variability="discrete" description="Exact time average of the voltage of leg c over the last step"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="v_cm_avg" valueReference="51" causality="output" variability="discrete" description="Common-mode voltage (v_a + v_b + v_c)/3 averaged over the last step (a star-connected motor does not see it)"><Real quantity="Voltage" unit="V"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="state" valueReference="52" causality="output" variability="discrete" description="Switching state of the last tick: bit 0 = leg a high, bit 1 = leg b, bit 2 = leg c (0 and 7 are the zero vectors)"><Integer min="0" max="7"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="switch_count" valueReference="53" causality="output" variability="discrete" description="Leg transitions of all three legs since the start"><Integer/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="switch_count_a" valueReference="54" causality="output" variability="discrete" description="Transitions of leg a since the start"><Integer/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="switch_count_b" valueReference="55" causality="output" variability="discrete" description="Transitions of leg b since the start"><Integer/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="switch_count_c" valueReference="56" causality="output" variability="discrete" description="Transitions of leg c since the start"><Integer/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="switching_rate" valueReference="57" causality="output" variability="discrete" description="Switching rate per leg: switch_count / 3 per second of simulated time"><Real quantity="Frequency" unit="Hz"/></ScalarVariable>
    <!-- 40 --><ScalarVariable name="switching_rate_recent" valueReference="58" causality="output" variability="discrete" description="Switching rate per leg over the last fundamental period, the last round(fs/eval_frequency) ticks (all ticks so far while fewer have run, or if eval_frequency = 0)"><Real quantity="Frequency" unit="Hz"/></ScalarVariable>
    <!-- 41 --><ScalarVariable name="y_peak" valueReference="59" causality="output" variability="discrete" description="Largest abs(quantizer input y) so far, in units of v_full_scale"><Real/></ScalarVariable>
    <!-- 42 --><ScalarVariable name="overload" valueReference="60" causality="output" variability="discrete" description="abs(y) has left the stability bound (4/3)*sum(abs(h)) (sticky; the step where it first happens returns fmi2Warning; the loop filter is reset on each overload): poll it in masters that drop warnings"><Boolean/></ScalarVariable>
    <!-- 43 --><ScalarVariable name="stability_margin" valueReference="61" causality="output" variability="discrete" description="(bound - y_peak)/bound: 1 at rest, 0 or below once overloaded"><Real/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
