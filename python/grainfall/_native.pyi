"""Type stubs of grainfall._native, the compiled part of grainfall (pyo3).

The classes are re-exported by ``grainfall``; the functions are wrapped by ``grainfall.prepare``,
``grainfall.drop`` and ``grainfall.impact``. The docstrings are the compiled ones (``help()``).
"""

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str
__all__ = [
    "Material",
    "Simulation",
    "Sample",
    "prepare",
    "drop_json",
    "impact_json",
    "__version__",
]

_Vec3 = Sequence[float]

@final
class Material:
    """A sphere material: shear modulus, Poisson's ratio, density, sliding and rolling friction."""

    def __new__(
        cls,
        shear_modulus_pa: float,
        poisson: float,
        density: float,
        friction: float,
        name: str = "custom",
        rolling_friction: float = 0.0,
    ) -> Material: ...
    @staticmethod
    def paper_aluminium() -> Material: ...
    @staticmethod
    def paper_steel() -> Material: ...
    @staticmethod
    def by_name(name: str) -> Material: ...
    @property
    def name(self) -> str: ...
    @property
    def shear_modulus_pa(self) -> float: ...
    @property
    def poisson(self) -> float: ...
    @property
    def density(self) -> float: ...
    @property
    def friction(self) -> float: ...
    @property
    def rolling_friction(self) -> float: ...
    @property
    def youngs_modulus_pa(self) -> float: ...
    def rayleigh_time(self, radius: float) -> float: ...

@final
class Simulation:
    """A DEM simulation: spheres, plane walls, the contact law, gravity and the time step."""

    def __new__(
        cls,
        contact: str = "hertz-mindlin",
        damping: str = "paper",
        beta: float = 0.002,
        gravity: _Vec3 = ...,  # (0, 0, -9.81)
        stiffness: Optional[float] = None,
        tangential: Optional[str] = None,
        tangential_damping: Optional[str] = None,
        x_gammat: Optional[float] = None,
        tangential_beta: Optional[float] = None,
        tangential_restitution: Optional[float] = None,
        rolling: Optional[str] = None,
        k_roll: Optional[float] = None,
        gamma_roll: Optional[float] = None,
    ) -> Simulation: ...
    def add_material(self, material: Material) -> int: ...
    def add_sphere(
        self,
        position: _Vec3,
        radius: float,
        material: int = 0,
        velocity: Optional[_Vec3] = None,
    ) -> int: ...
    def add_spheres(
        self, positions: ArrayLike, radii: Union[float, ArrayLike], material: int = 0
    ) -> NDArray[np.uint32]: ...
    def add_wall(
        self,
        name: str,
        point: _Vec3,
        normal: _Vec3,
        velocity: _Vec3 = ...,  # (0, 0, 0)
        rigid: bool = False,
        area: Optional[float] = None,
    ) -> int: ...
    def add_box(self, lo: _Vec3, hi: _Vec3) -> None: ...
    @property
    def wall_names(self) -> List[str]: ...
    def wall(self, name: str) -> Dict[str, Any]: ...
    def set_wall_velocity(self, name: str, velocity: _Vec3) -> None: ...
    def set_wall_point(self, name: str, point: _Vec3) -> None: ...
    def set_wall_active(self, name: str, active: bool) -> None: ...
    def set_damping(self, damping: str, beta: float) -> None: ...
    @property
    def gravity(self) -> List[float]: ...
    @gravity.setter
    def gravity(self, g: _Vec3) -> None: ...
    def set_dt_fraction(self, fraction: float) -> float: ...
    @property
    def dt(self) -> float: ...
    @dt.setter
    def dt(self, dt: float) -> None: ...
    @property
    def rayleigh_time(self) -> float: ...
    @property
    def time(self) -> float: ...
    @property
    def steps(self) -> int: ...
    def __len__(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @threads.setter
    def threads(self, n: int) -> None: ...
    def step(self, n: int = 1) -> None: ...
    def run(self, seconds: float) -> int: ...
    def positions(self) -> NDArray[np.float64]: ...
    def velocities(self) -> NDArray[np.float64]: ...
    def spins(self) -> NDArray[np.float64]: ...
    def forces(self) -> NDArray[np.float64]: ...
    def torques(self) -> NDArray[np.float64]: ...
    def radii(self) -> NDArray[np.float64]: ...
    def masses(self) -> NDArray[np.float64]: ...
    def material_indices(self) -> NDArray[np.float64]: ...
    def ids(self) -> NDArray[np.uint32]: ...
    def set_velocity(self, id: int, velocity: _Vec3) -> None: ...
    def set_velocities(self, v: ArrayLike) -> None: ...
    def set_spin(self, id: int, omega: _Vec3) -> None: ...
    def set_position(self, id: int, position: _Vec3) -> None: ...
    def contacts(self) -> Dict[str, NDArray[Any]]: ...
    def energy(self) -> Dict[str, float]: ...
    def coordination(self) -> Dict[str, float]: ...
    def unbalanced_force_ratio(self) -> float: ...
    def max_overlap_ratio(self) -> float: ...
    def write_vtp(self, path: str, binary: bool = True) -> None: ...
    def copy(self) -> Simulation: ...

@final
class Sample:
    """A prepared sample: the state at rest in its prism, its scenario and preparation."""

    @staticmethod
    def load(path: str) -> Sample: ...
    def save(self, path: str) -> None: ...
    @property
    def simulation(self) -> Simulation: ...
    @simulation.setter
    def simulation(self, sim: Simulation) -> None: ...
    @property
    def scenario(self) -> Dict[str, Any]: ...
    @property
    def preparation(self) -> Dict[str, Any]: ...
    @staticmethod
    def import_packing(
        path: str,
        format: str,
        material: str = "aluminium",
        wall: str = "same",
        container_mm: Optional[_Vec3] = None,
        scenario: Optional[str] = None,
        name: Optional[str] = None,
    ) -> Sample: ...
    def export(self, path: str, format: str) -> None: ...
    def __len__(self) -> int: ...

def prepare(scenario: Optional[str] = None, threads: Optional[int] = None) -> Sample: ...
def drop_json(
    sample: Sample,
    beta: Optional[float] = None,
    h0_mm: Optional[float] = None,
    damping: Optional[str] = None,
    dt_fraction: Optional[float] = None,
    threads: Optional[int] = None,
    name: Optional[str] = None,
    tangential: Optional[str] = None,
    tangential_damping: Optional[str] = None,
    x_gammat: Optional[float] = None,
    tangential_beta: Optional[float] = None,
    tangential_restitution: Optional[float] = None,
    rolling: Optional[str] = None,
    rolling_friction: Optional[float] = None,
    k_roll: Optional[float] = None,
    gamma_roll: Optional[float] = None,
) -> Tuple[str, Simulation]: ...
def impact_json(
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
) -> str: ...
