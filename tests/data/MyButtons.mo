within;
package MyButtons "A user's own buttons, written against the button contract (fmus/README.md)"
  model DomeButton "Rubber-dome key: linear dome springs from rest, a hard stop at 3 mm"
    input Real f_contact(unit="N") "Force of the finger pulp on the cap (>= 0, down)";
    input Real s_finger(unit="m") "Finger pulp surface position";
    output Real s_cap(unit="m") "Cap top position (0 at rest)";
    output Real v_cap(unit="m/s") "Cap velocity";
    output Real x_b(unit="m") "Transducer signal: travel";
    parameter Real x_make(unit="m") = 0.0015 "Activation when x_b >= x_make";
    parameter Real x_break(unit="m") = 0.001 "Release when x_b <= x_break";
    parameter Real m(unit="kg", min=0) = 0.001 "Moving mass";
    parameter Real k(unit="N/m", min=0) = 250 "Dome stiffness";
    parameter Real c(unit="N.s/m", min=0) = 0.3 "Dome damping";
    parameter Real x_stop(unit="m", min=0) = 0.003 "Travel at the hard stop";
    parameter Real k_stop(unit="N/m", min=0) = 1e5 "Stop stiffness";
    parameter Integer n_domes(min=1) = 1 "Domes side by side under the cap (their springs add)";
    parameter Boolean hard_stop = true "A hard stop at x_stop (false: the domes alone)";
    Real s(unit="m", start=0, fixed=true) "Cap position";
    Real v(unit="m/s", start=0, fixed=true) "Cap velocity";
    Real f_stop(unit="N") "Stop force (>= 0, up)";
  equation
    der(s) = v;
    f_stop = if hard_stop then noEvent(if -s > x_stop then k_stop*(-s - x_stop) else 0) else 0;
    m*der(v) = -f_contact - n_domes*k*s - c*v + f_stop;
    s_cap = s;
    v_cap = v;
    x_b = -s;
  end DomeButton;

  model ContactDome "DomeButton's dome and stop with a switch contact for its transducer, closed from 1.5 mm of travel"
    input Real f_contact(unit="N") "Force of the finger pulp on the cap (>= 0, down)";
    input Real s_finger(unit="m") "Finger pulp surface position";
    output Real s_cap(unit="m") "Cap top position (0 at rest)";
    output Real v_cap(unit="m/s") "Cap velocity";
    output Boolean x_b "Switch contact: closed (true) from x_contact of travel on";
    parameter Real x_contact(unit="m", min=0) = 0.0015 "Travel at which the contact closes";
    parameter Real m(unit="kg", min=0) = 0.001 "Moving mass";
    parameter Real k(unit="N/m", min=0) = 250 "Dome stiffness";
    parameter Real c(unit="N.s/m", min=0) = 0.3 "Dome damping";
    parameter Real x_stop(unit="m", min=0) = 0.003 "Travel at the hard stop";
    parameter Real k_stop(unit="N/m", min=0) = 1e5 "Stop stiffness";
    Real s(unit="m", start=0, fixed=true) "Cap position";
    Real v(unit="m/s", start=0, fixed=true) "Cap velocity";
    Real f_stop(unit="N") "Stop force (>= 0, up)";
  equation
    der(s) = v;
    f_stop = noEvent(if -s > x_stop then k_stop*(-s - x_stop) else 0);
    m*der(v) = -f_contact - k*s - c*v + f_stop;
    s_cap = s;
    v_cap = v;
    x_b = noEvent(-s >= x_contact);
  end ContactDome;

  model SameLinear "The shipped linear switch's wrapper, written again by a user"
    extends NeuroMechanic.FMUs.BaseClasses.PartialButton(x_b(unit="m"));
    parameter Real x_make(unit="m") = 0.002 "Activation when x_b >= x_make";
    parameter Real x_break(unit="m") = 0.0019 "Release when x_b <= x_break";
    NeuroMechanic.Components.LinearButton button(x_make=x_make, x_break=x_break) "Button";
  equation
    connect(push.flange, button.flange);
    connect(s_finger, button.s_finger);
    s_cap = button.flange.s;
    v_cap = button.v;
    x_b = button.x_b;
  end SameLinear;

  model CountingDome "DomeButton's dome and stop with a transducer that counts whole 0.5 mm steps of travel"
    input Real f_contact(unit="N") "Force of the finger pulp on the cap (>= 0, down)";
    input Real s_finger(unit="m") "Finger pulp surface position";
    output Real s_cap(unit="m") "Cap top position (0 at rest)";
    output Real v_cap(unit="m/s") "Cap velocity";
    output Integer x_b "Transducer signal: whole steps of travel";
    parameter Real x_step(unit="m", min=0) = 0.0005 "Travel per step of the count";
    parameter Integer x_make = 3 "Activation when x_b >= x_make (1.5 mm)";
    parameter Integer x_break = 2 "Release when x_b <= x_break (1 mm)";
    parameter Real m(unit="kg", min=0) = 0.001 "Moving mass";
    parameter Real k(unit="N/m", min=0) = 250 "Dome stiffness";
    parameter Real c(unit="N.s/m", min=0) = 0.3 "Dome damping";
    parameter Real x_stop(unit="m", min=0) = 0.003 "Travel at the hard stop";
    parameter Real k_stop(unit="N/m", min=0) = 1e5 "Stop stiffness";
    Real s(unit="m", start=0, fixed=true) "Cap position";
    Real v(unit="m/s", start=0, fixed=true) "Cap velocity";
    Real f_stop(unit="N") "Stop force (>= 0, up)";
  equation
    der(s) = v;
    f_stop = noEvent(if -s > x_stop then k_stop*(-s - x_stop) else 0);
    m*der(v) = -f_contact - k*s - c*v + f_stop;
    s_cap = s;
    v_cap = v;
    x_b = integer(-s / x_step + 1e-9);
  end CountingDome;
end MyButtons;
