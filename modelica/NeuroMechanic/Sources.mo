within NeuroMechanic;
package Sources "Signal sources: the neural command, and the signal-driven flange sources of the causal FMU wrappers"
  model Force "External force acting on a flange, driven by a signal"
    NeuroMechanic.Interfaces.RealInput f(unit="N") "Force acting on the connected flange (positive up)" annotation (Placement(transformation(extent={{-140,-20},{-100,20}})));
    NeuroMechanic.Interfaces.Flange_b flange "Flange on which the force acts" annotation (Placement(transformation(extent={{-10,90},{10,110}})));
  equation
    flange.f = -f;
    annotation (Icon(coordinateSystem(preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Polygon(points={{0,100},{-20,60},{20,60},{0,100}}, lineColor={0,127,0}, fillColor={0,127,0}, fillPattern=FillPattern.Solid), Line(points={{0,60},{0,-60}}, color={0,127,0}), Text(extent={{-150,150},{150,110}}, textString="%name", textColor={0,0,255})}));
  end Force;

  model Position "Forced movement of a flange, driven by a signal"
    NeuroMechanic.Interfaces.RealInput s_ref(unit="m") "Reference position of flange" annotation (Placement(transformation(extent={{-140,-20},{-100,20}})));
    NeuroMechanic.Interfaces.Flange_b flange "Flange moved to s_ref" annotation (Placement(transformation(extent={{-10,90},{10,110}})));
  equation
    flange.s = s_ref;
    annotation (Icon(coordinateSystem(preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Rectangle(extent={{-60,60},{60,-60}}, lineColor={0,127,0}, fillColor={255,255,255}, fillPattern=FillPattern.Solid), Text(extent={{-50,40},{50,-40}}, textString="s"), Text(extent={{-150,150},{150,110}}, textString="%name", textColor={0,0,255})}));
  end Position;

  block RectangularCommand "Rectangular motor command of the neural channel: u = tau for mu <= time < mu + sigma, else 0 (paper Eq. 1)"
    parameter NeuroMechanic.Units.Time mu(min=0) = 0.1 "Onset of the command";
    parameter Real tau(unit="1", min=0, max=1) = 0.35 "Amplitude, as a fraction of full excitation";
    parameter NeuroMechanic.Units.Time sigma(min=0) = 0.12 "Duration of the command";
    NeuroMechanic.Interfaces.RealOutput u(unit="1") "Neural excitation of a muscle" annotation (Placement(transformation(extent={{100,-10},{120,10}})));
  equation
    u = noEvent(if time >= mu and time < mu + sigma then tau else 0);
    annotation (Icon(coordinateSystem(preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Rectangle(extent={{-100,-100},{100,100}}, lineColor={0,0,127}, fillColor={255,255,255}, fillPattern=FillPattern.Solid), Line(points={{-80,-60},{-40,-60},{-40,60},{30,60},{30,-60},{80,-60}}, color={0,0,127}), Text(extent={{-150,150},{150,110}}, textString="%name", textColor={0,0,255})}), Documentation(info="<html><p>The command &theta; = (&mu;, &tau;, &sigma;) of the
paper's Eq. 1 as the excitation it sends: the noise-free pulse. The orchestrator
(<code>pyneuromech.neural</code>) adds the neuromuscular noise and the pacemaker's gating of the
onset before it sends the same pulse to a press FMU's <code>u_ag</code>; this block lets a press
be simulated as it is in a Modelica tool. The edges are not events (<code>noEvent</code>): the
fixed-step solver of this project's FMUs takes them at its next step.</p></html>"));
  end RectangularCommand;
end Sources;
