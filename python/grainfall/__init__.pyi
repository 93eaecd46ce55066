"""Type stubs of grainfall: the classes of the compiled part and the Python wrappers.

Every keyword of ``impact`` and ``drop`` is spelt out here (the functions take them as
``**options`` / ``**contact`` at run time), so editors complete and check them.
"""

import os
from typing import Any, Dict, Iterable, KeysView, List, Optional, Tuple, Union

from ._native import Material as Material
from ._native import Sample as Sample
from ._native import Simulation as Simulation

__all__ = [
    "Material",
    "Simulation",
    "Sample",
    "Result",
    "impact",
    "restitution",
    "prepare",
    "drop",
    "calibrate",
    "__version__",
]

__version__: str

class Result:
    """A protocol's result: its fields (those of the CLI's JSON) as attributes."""

    def __init__(self, d: Dict[str, Any]) -> None: ...
    def __getattr__(self, name: str) -> Any: ...
    def __getitem__(self, name: str) -> Any: ...
    def __contains__(self, name: object) -> bool: ...
    def keys(self) -> KeysView[str]: ...
    def to_dict(self) -> Dict[str, Any]: ...

def impact(
    *,
    material: Union[str, Material, None] = None,
    target: str = "plate",
    speed: float = 0.1,
    angle_deg: float = 0.0,
    spin_rad_s: float = 0.0,
    beta: Optional[float] = None,
    restitution: Optional[float] = None,
    damping: str = "paper",
    wall: str = "same",
    radius_mm: float = 4.0,
    dt_s: Optional[float] = None,
    shear_modulus_pa: Optional[float] = None,
    youngs_modulus_pa: Optional[float] = None,
    poisson: Optional[float] = None,
    density: Optional[float] = None,
    friction: Optional[float] = None,
    target_radius_mm: Optional[float] = None,
    target_density: Optional[float] = None,
    target_speed: float = 0.0,
    target_spin_rad_s: float = 0.0,
    target_fixed: bool = False,
    trace: bool = False,
    tangential: Optional[str] = None,
    tangential_damping: Optional[str] = None,
    x_gammat: Optional[float] = None,
    tangential_beta: Optional[float] = None,
    tangential_restitution: Optional[float] = None,
    rolling: Optional[str] = None,
    rolling_friction: Optional[float] = None,
    k_roll: Optional[float] = None,
    gamma_roll: Optional[float] = None,
) -> Result: ...
def restitution(
    material: Union[str, Material] = "aluminium",
    target: str = "plate",
    betas: Iterable[float] = (0.0005, 0.001, 0.002, 0.003, 0.005, 0.01, 0.02, 0.05, 0.1),
    speed: float = 0.1,
    damping: str = "paper",
) -> List[Result]: ...
def prepare(
    scenario: Union[str, "os.PathLike[str]", None] = None, threads: Optional[int] = None
) -> Sample: ...
def drop(
    sample: Sample,
    beta: Optional[float] = None,
    h0_mm: Optional[float] = None,
    damping: Optional[str] = None,
    dt_fraction: Optional[float] = None,
    threads: Optional[int] = None,
    name: Optional[str] = None,
    *,
    tangential: Optional[str] = None,
    tangential_damping: Optional[str] = None,
    x_gammat: Optional[float] = None,
    tangential_beta: Optional[float] = None,
    tangential_restitution: Optional[float] = None,
    rolling: Optional[str] = None,
    rolling_friction: Optional[float] = None,
    k_roll: Optional[float] = None,
    gamma_roll: Optional[float] = None,
) -> Result: ...
def drop_with_state(
    sample: Sample,
    beta: Optional[float] = None,
    h0_mm: Optional[float] = None,
    damping: Optional[str] = None,
    dt_fraction: Optional[float] = None,
    threads: Optional[int] = None,
    name: Optional[str] = None,
    *,
    tangential: Optional[str] = None,
    tangential_damping: Optional[str] = None,
    x_gammat: Optional[float] = None,
    tangential_beta: Optional[float] = None,
    tangential_restitution: Optional[float] = None,
    rolling: Optional[str] = None,
    rolling_friction: Optional[float] = None,
    k_roll: Optional[float] = None,
    gamma_roll: Optional[float] = None,
) -> Tuple[Result, Simulation]: ...
def calibrate(
    folder: Union[str, "os.PathLike[str]"],
    measured: Union[str, "os.PathLike[str]"],
    priors: Dict[str, Any],
) -> Dict[str, Any]: ...
