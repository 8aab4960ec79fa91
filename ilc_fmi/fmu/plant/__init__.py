"""The plant FMU of an arm (`<arm>.fmu`; the iiwa's iiwa14.fmu): CasADi C code of its dynamics inside a native
FMI wrapper."""

from .build import PlantBuildError, build_plant_fmu

__all__ = ["PlantBuildError", "build_plant_fmu"]
