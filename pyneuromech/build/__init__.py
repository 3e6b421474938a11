"""Build step: Modelica sources -> pymoca -> CasADi explicit ODE -> C -> FMI 2.0 (co-simulation, model exchange) and 3.0 FMUs."""

#: The FMI 2.0 interfaces a built FMU may provide, as OpenModelica names them (its fmuType):
#: "cs" co-simulation (RK4 inside fmi2DoStep), "me" model exchange (its importer integrates
#: it), "me_cs" both. Here, not in fmu.py, so that the CLI names them without loading CasADi.
FMI_TYPES = ("cs", "me", "me_cs")
