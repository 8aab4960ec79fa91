"""The learning controller: the law as plain numpy (`law`, `memory`), the Python-backed FMU that wraps it and
its twin in C (`native_build`)."""

from .build import build_controller_fmu
from .native_build import build_native_controller_fmu

__all__ = ["build_controller_fmu", "build_native_controller_fmu"]
