"""Build step: Modelica sources -> pymoca -> CasADi explicit ODE -> C -> FMI 2.0 CS FMUs."""
