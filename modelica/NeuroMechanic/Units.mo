within NeuroMechanic;
package Units "SI unit types used by NeuroMechanic (subset of Modelica.Units.SI)"
  type Position = Real(quantity="Length", unit="m") "Position on the vertical axis (positive up)";
  type Distance = Real(quantity="Length", unit="m") "Distance or length";
  type Length = Real(quantity="Length", unit="m") "Length";
  type Velocity = Real(quantity="Velocity", unit="m/s") "Velocity (positive up)";
  type Acceleration = Real(quantity="Acceleration", unit="m/s2") "Acceleration";
  type Force = Real(quantity="Force", unit="N") "Force";
  type Mass = Real(quantity="Mass", unit="kg", min=0) "Mass";
  type Density = Real(quantity="Density", unit="kg/m3", min=0) "Density";
  type Area = Real(quantity="Area", unit="m2") "Area";
  type Time = Real(quantity="Time", unit="s") "Time";
  type Frequency = Real(quantity="Frequency", unit="Hz") "Frequency";
  type TranslationalSpringConstant = Real(quantity="TranslationalSpringConstant", unit="N/m") "Translational spring constant";
  type TranslationalDampingConstant = Real(quantity="TranslationalDampingConstant", unit="N.s/m") "Translational damping constant";
  type ReciprocalLength = Real(quantity="ReciprocalLength", unit="1/m") "Reciprocal length";
  type Impulse = Real(quantity="Impulse", unit="N.s") "Force times time";
  type DimensionlessRatio = Real(unit="1") "Dimensionless ratio";
end Units;
