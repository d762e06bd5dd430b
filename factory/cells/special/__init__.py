"""The special cells of the seed's lines: the AS/RS of bar-coded order pallets
(:mod:`.asrs`), pretest of key components (:mod:`.pretest`) and sensor-guided robotic
drilling of airframe panels (:mod:`.drilling`)."""

from .asrs import Asrs, AsrsConfig
from .drilling import Drilling, DrillingConfig, InterpolationConfig
from .pretest import Pretest, PretestConfig

__all__ = ["Asrs", "AsrsConfig", "Drilling", "DrillingConfig", "InterpolationConfig", "Pretest", "PretestConfig"]
