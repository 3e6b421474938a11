within NeuroMechanic;
package Sources "Signal-driven sources used by the causal FMU wrappers"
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
end Sources;
