within NeuroMechanic;
package Sources "Signal sources: the neural command, and the signal-driven flange sources of the causal FMU wrappers"
  model Force "External force acting on a flange, driven by a signal"
    NeuroMechanic.Interfaces.RealInput f(unit="N") "Force acting on the connected flange (positive up)";
    NeuroMechanic.Interfaces.Flange_b flange "Flange on which the force acts";
  equation
    flange.f = -f;
  end Force;

  model Position "Forced movement of a flange, driven by a signal"
    NeuroMechanic.Interfaces.RealInput s_ref(unit="m") "Reference position of flange";
    NeuroMechanic.Interfaces.Flange_b flange "Flange moved to s_ref";
  equation
    flange.s = s_ref;
  end Position;

  block RectangularCommand "Rectangular motor command of the neural channel: u = tau for mu <= time < mu + sigma, else 0 (paper Eq. 1)"
    parameter NeuroMechanic.Units.Time mu(min=0) = 0.1 "Onset of the command";
    parameter Real tau(unit="1", min=0, max=1) = 0.35 "Amplitude, as a fraction of full excitation";
    parameter NeuroMechanic.Units.Time sigma(min=0) = 0.12 "Duration of the command";
    NeuroMechanic.Interfaces.RealOutput u(unit="1") "Neural excitation of a muscle";
  equation
    u = noEvent(if time >= mu and time < mu + sigma then tau else 0);
    annotation (Documentation(info="<html><p>The command &theta; = (&mu;, &tau;, &sigma;) of the
paper's Eq. 1 as the excitation it sends: the noise-free pulse. The orchestrator
(<code>pyneuromech.neural</code>) adds the neuromuscular noise and the pacemaker's gating of the
onset before it sends the same pulse to a press FMU's <code>u_ag</code>; this block lets a press
be simulated as it is in a Modelica tool. The edges are not events (<code>noEvent</code>): the
fixed-step solver of this project's FMUs takes them at its next step.</p></html>"));
  end RectangularCommand;
end Sources;
