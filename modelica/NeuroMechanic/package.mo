within ;
package NeuroMechanic "Neuromechanics of a button press (Oulasvirta, Kim & Lee, CHI 2018): finger, Hill muscles, buttons"
  annotation (Documentation(info="<html>
<p>One vertical translational axis, metres, positive up (docs/DESIGN.md section 1).
s = 0 is the button cap top at rest. Button travel x = -s_cap.
Contact force f_contact &gt;= 0 is the force the finger pulp pushes the cap down with.</p>
<p>Self-contained: no dependency on the Modelica Standard Library. All switching is written
with noEvent(...) so that the generated FMUs need no event handling; the activation event
(make/break with hysteresis) is detected by the orchestrator, not here.</p>
</html>"));
end NeuroMechanic;
