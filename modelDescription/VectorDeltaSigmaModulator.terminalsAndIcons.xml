<?xml version="1.0" encoding="UTF-8"?>
<!-- terminalsAndIcons/terminalsAndIcons.xml of dist/fmi3/VectorDeltaSigmaModulator.fmu (FMI 3.0, fmi3TerminalsAndIcons.xsd).
     Hand-written; `fmi-build package` checks it against modelDescription/VectorDeltaSigmaModulator.xml
     and packs it with the PNGs drive_study.icons draws. The kinds are those of the other FMUs
     (see DeltaSigmaModulator.terminalsAndIcons.xml): a ThreePhaseVoltage terminal holds the
     members a, b, c and, nested, each leg again as a PhaseVoltage terminal, so that the three
     references plug into a source's three phases and the three legs into the motor's. -->
<fmiTerminalsAndIcons fmiVersion="3.0">
  <GraphicalRepresentation>
    <CoordinateSystem x1="-100" y1="-100" x2="100" y2="100" suggestedScalingFactorTo_mm="0.1"/>
    <Icon x1="-100" y1="-100" x2="100" y2="100"/>
  </GraphicalRepresentation>
  <Terminals>
    <Terminal name="v_ref" matchingRule="plug" terminalKind="_deltasigma-drive_ThreePhaseVoltage" description="the three leg references (V)">
      <TerminalMemberVariable variableName="v_a_ref" memberName="a" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_b_ref" memberName="b" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_c_ref" memberName="c" variableKind="signal"/>
      <Terminal name="a" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg a">
        <TerminalMemberVariable variableName="v_a_ref" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="b" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg b">
        <TerminalMemberVariable variableName="v_b_ref" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="c" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg c">
        <TerminalMemberVariable variableName="v_c_ref" memberName="v" variableKind="signal"/>
      </Terminal>
      <TerminalGraphicalRepresentation x1="-120" y1="30" x2="-100" y2="50" iconBaseName="input"/>
    </Terminal>
    <Terminal name="v_ref_block" matchingRule="plug" terminalKind="_deltasigma-drive_ThreePhaseVoltageBlock" description="the references of each tick (FMI 3.0 block inputs)">
      <TerminalMemberVariable variableName="v_a_ref_block" memberName="a" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_b_ref_block" memberName="b" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_c_ref_block" memberName="c" variableKind="signal"/>
      <Terminal name="a" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltageBlock" description="leg a">
        <TerminalMemberVariable variableName="v_a_ref_block" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="b" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltageBlock" description="leg b">
        <TerminalMemberVariable variableName="v_b_ref_block" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="c" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltageBlock" description="leg c">
        <TerminalMemberVariable variableName="v_c_ref_block" memberName="v" variableKind="signal"/>
      </Terminal>
      <TerminalGraphicalRepresentation x1="-120" y1="-40" x2="-100" y2="-20" iconBaseName="input"/>
    </Terminal>
    <Terminal name="v" matchingRule="plug" terminalKind="_deltasigma-drive_ThreePhaseVoltage" description="the leg voltages (V) in force at t + h">
      <TerminalMemberVariable variableName="v_a" memberName="a" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_b" memberName="b" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_c" memberName="c" variableKind="signal"/>
      <Terminal name="a" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg a">
        <TerminalMemberVariable variableName="v_a" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="b" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg b">
        <TerminalMemberVariable variableName="v_b" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="c" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg c">
        <TerminalMemberVariable variableName="v_c" memberName="v" variableKind="signal"/>
      </Terminal>
      <TerminalGraphicalRepresentation x1="100" y1="45" x2="120" y2="65" iconBaseName="output"/>
    </Terminal>
    <Terminal name="v_avg" matchingRule="plug" terminalKind="_deltasigma-drive_ThreePhaseVoltage" description="the leg voltages (V), exact means over the step">
      <TerminalMemberVariable variableName="v_a_avg" memberName="a" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_b_avg" memberName="b" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_c_avg" memberName="c" variableKind="signal"/>
      <Terminal name="a" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg a">
        <TerminalMemberVariable variableName="v_a_avg" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="b" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg b">
        <TerminalMemberVariable variableName="v_b_avg" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="c" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltage" description="leg c">
        <TerminalMemberVariable variableName="v_c_avg" memberName="v" variableKind="signal"/>
      </Terminal>
      <TerminalGraphicalRepresentation x1="100" y1="15" x2="120" y2="35" iconBaseName="output"/>
    </Terminal>
    <Terminal name="v_block" matchingRule="plug" terminalKind="_deltasigma-drive_ThreePhaseVoltageBlock" description="the leg voltages of each tick (FMI 3.0 block outputs)">
      <TerminalMemberVariable variableName="v_a_block" memberName="a" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_b_block" memberName="b" variableKind="signal"/>
      <TerminalMemberVariable variableName="v_c_block" memberName="c" variableKind="signal"/>
      <Terminal name="a" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltageBlock" description="leg a">
        <TerminalMemberVariable variableName="v_a_block" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="b" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltageBlock" description="leg b">
        <TerminalMemberVariable variableName="v_b_block" memberName="v" variableKind="signal"/>
      </Terminal>
      <Terminal name="c" matchingRule="plug" terminalKind="_deltasigma-drive_PhaseVoltageBlock" description="leg c">
        <TerminalMemberVariable variableName="v_c_block" memberName="v" variableKind="signal"/>
      </Terminal>
      <TerminalGraphicalRepresentation x1="100" y1="-40" x2="120" y2="-20" iconBaseName="output"/>
    </Terminal>
  </Terminals>
</fmiTerminalsAndIcons>
