"""Identification of the joint parameters from test-bed measurements (Sec. V)."""

from .data import Measurements, columns_for, load_measurements, read_measurements
from .excitation import (
    load_excitation,
    multisine,
    read_excitation,
    save_excitation,
    simulate_experiment,
    write_excitation,
)
from .fit import Identification, Parameter, identify
from .validate import Validation, plot_validation, validate

__all__ = [
    "Identification",
    "Measurements",
    "Parameter",
    "Validation",
    "columns_for",
    "identify",
    "load_excitation",
    "load_measurements",
    "multisine",
    "plot_validation",
    "read_excitation",
    "read_measurements",
    "save_excitation",
    "simulate_experiment",
    "validate",
    "write_excitation",
]
