within NeuroMechanic;
package Interfaces "Connectors and partial models (after Modelica.Mechanics.Translational.Interfaces)"
  connector Flange_a "Translational flange (left/lower side, filled square)"
    NeuroMechanic.Units.Position s "Absolute position of flange";
    flow NeuroMechanic.Units.Force f "Cut force acting on the component at the flange (positive up)";
    annotation (Icon(coordinateSystem(preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Rectangle(extent={{-100,-100},{100,100}}, lineColor={0,127,0}, fillColor={0,127,0}, fillPattern=FillPattern.Solid)}), Documentation(info="<html><p>As Modelica.Mechanics.Translational.Interfaces.Flange_a:
the position <code>s</code> of the cut plane on the vertical axis (positive up) and the cut force
<code>f</code> acting on the component there, positive in the direction of the axis.</p></html>"));
  end Flange_a;

  connector Flange_b "Translational flange (right/upper side, open square)"
    NeuroMechanic.Units.Position s "Absolute position of flange";
    flow NeuroMechanic.Units.Force f "Cut force acting on the component at the flange (positive up)";
    annotation (Icon(coordinateSystem(preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Rectangle(extent={{-100,-100},{100,100}}, lineColor={0,127,0}, fillColor={255,255,255}, fillPattern=FillPattern.Solid)}));
  end Flange_b;

  connector RealInput = input Real "'input Real' as connector" annotation (Icon(coordinateSystem(
      preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Polygon(points={{-100,100},{100,0},
      {-100,-100},{-100,100}}, lineColor={0,0,127}, fillColor={0,0,127}, fillPattern=FillPattern.Solid)}));
  connector RealOutput = output Real "'output Real' as connector" annotation (Icon(coordinateSystem(
      preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Polygon(points={{-100,100},{100,0},
      {-100,-100},{-100,100}}, lineColor={0,0,127}, fillColor={255,255,255}, fillPattern=FillPattern.Solid)}));

  partial model PartialTwoFlanges "Component with two translational flanges"
    NeuroMechanic.Interfaces.Flange_a flange_a "Flange a (lower side)" annotation (Placement(transformation(extent={{-10,-110},{10,-90}})));
    NeuroMechanic.Interfaces.Flange_b flange_b "Flange b (upper side)" annotation (Placement(transformation(extent={{-10,90},{10,110}})));
  end PartialTwoFlanges;

  partial model PartialCompliant "Compliant connection of two translational flanges (massless)"
    extends NeuroMechanic.Interfaces.PartialTwoFlanges;
    NeuroMechanic.Units.Distance s_rel "Relative distance (= flange_b.s - flange_a.s)";
    NeuroMechanic.Units.Force f "Force between flanges (positive = tension, pulls the flanges together)";
  equation
    s_rel = flange_b.s - flange_a.s;
    flange_b.f = f;
    flange_a.f = -f;
  end PartialCompliant;

  partial model PartialButton "Button: the surface the finger presses and the transducer signal the display thresholds"
    NeuroMechanic.Interfaces.Flange_a flange "The surface the finger pulp presses (the cap top)" annotation (Placement(transformation(extent={{-10,90},{10,110}})));
    NeuroMechanic.Interfaces.RealInput s_finger(unit="m") "Finger pulp surface position (for transducers that need it)" annotation (Placement(transformation(extent={{-140,-20},{-100,20}})));
    NeuroMechanic.Units.Velocity v "Velocity of the surface (the pulp's damping needs it)";
    Real x_b "Transducer signal: activation when x_b >= x_make, release when x_b <= x_break";
    annotation (Documentation(info="<html><p>What a press system needs of a button
(<code>Examples.BaseClasses.PartialPress</code>): the surface's flange, which the finger's
pulp side connects to; the surface's velocity <code>v</code>, which the finger's pulp damping
takes as its <code>v_cap</code> input (the build does no index reduction, so a velocity cannot
be derived from the flange's position); the finger's position <code>s_finger</code> for a
transducer that senses the finger rather than the surface (contact area, a plane in the air);
and the transducer signal <code>x_b</code>. An extending button gives <code>x_b</code> its unit
(<code>x_b(unit=\"m\")</code>) and declares its make and break thresholds
<code>x_make</code> and <code>x_break</code> in that unit (docs/DESIGN.md section 4).</p></html>"));
  end PartialButton;

  model Fixed "Flange fixed in the housing at a given position"
    parameter NeuroMechanic.Units.Position s0 = 0 "Fixed offset position of housing";
    NeuroMechanic.Interfaces.Flange_b flange "Flange fixed in housing" annotation (Placement(transformation(extent={{-10,-10},{10,10}})));
  equation
    flange.s = s0;
    annotation (Icon(coordinateSystem(preserveAspectRatio=true, extent={{-100,-100},{100,100}}), graphics={Line(points={{-80,-40},{80,-40}}), Line(points={{0,-40},{0,-10}}), Line(points={{-80,-60},{-60,-40}}), Line(points={{-40,-60},{-20,-40}}), Line(points={{0,-60},{20,-40}}), Line(points={{40,-60},{60,-40}}), Text(extent={{-150,-70},{150,-110}}, textString="%name", textColor={0,0,255})}));
  end Fixed;
end Interfaces;
