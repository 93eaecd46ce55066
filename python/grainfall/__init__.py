"""grainfall: a discrete element method (DEM) simulator for granular materials.

Hertz normal contacts, simplified Mindlin tangential contacts with Coulomb friction, and the
mass-proportional damping model of Zhou et al., driven from Python:

>>> import grainfall as gf
>>> r = gf.impact(material="steel", target="plate", speed=0.1, beta=0.0)
>>> round(r.restitution, 3)
1.0

Everything is in SI units; arrays are numpy copies with rows in sphere-id order. Bad input
raises ValueError with grainfall's message; long calls release the GIL and honour Ctrl-C.
"""

import json as _json

from . import _native
from ._native import Material, Sample, Simulation

__all__ = [
    "Material",
    "Simulation",
    "Sample",
    "Result",
    "impact",
    "restitution",
    "prepare",
    "drop",
    "__version__",
]

__version__ = _native.__version__


class Result:
    """A protocol's result: its fields (those of the CLI's JSON) as attributes.

    Nested objects (e.g. ``r.hertz``) are Results too; ``to_dict()`` gives the plain dict.
    """

    __slots__ = ("_d",)

    def __init__(self, d):
        object.__setattr__(self, "_d", dict(d))

    def __getattr__(self, name):
        try:
            v = self._d[name]
        except KeyError:
            raise AttributeError(
                f"result has no field {name!r} (fields: {', '.join(self._d)})"
            ) from None
        return Result(v) if isinstance(v, dict) else v

    def __setattr__(self, name, value):
        raise AttributeError("results are read-only")

    def __getitem__(self, name):
        return self._d[name]

    def __contains__(self, name):
        return name in self._d

    def __dir__(self):
        return list(self._d) + ["to_dict", "keys"]

    def keys(self):
        """The field names."""
        return self._d.keys()

    def to_dict(self):
        """The fields as a plain dict (a deep copy)."""
        return _json.loads(_json.dumps(self._d))

    def __eq__(self, other):
        return isinstance(other, Result) and self._d == other._d

    def __repr__(self):
        items = ", ".join(
            f"{k}={v!r}" for k, v in self._d.items() if not isinstance(v, (dict, list))
        )
        return f"Result({items})"


def impact(**options):
    """One impact of a sphere on a plate or a sphere (no gravity), like ``grainfall impact``.

    Keywords (defaults as the CLI's): material ("aluminium", "steel" or a Material),
    target ("plate"/"sphere"), speed (m/s, 0.1), angle_deg, spin_rad_s, beta (0.002) or
    restitution (finds beta), damping ("paper", "paper-no-rotation", "tsuji",
    "tsuji-particle-mass", "none"), wall ("same"/"rigid"), radius_mm (4), dt_s,
    shear_modulus_pa or youngs_modulus_pa, poisson, density, friction, target_radius_mm,
    target_density, target_speed, target_spin_rad_s, target_fixed, trace; the contact
    sub-models tangential ("mindlin", "mindlin_rescale", "mindlin/force",
    "mindlin_rescale/force"), tangential_damping ("none", "x_gammat", "tsuji") with x_gammat,
    tangential_beta or tangential_restitution, rolling ("none", "constant-torque") and
    rolling_friction.

    Returns a Result with the fields of ``grainfall impact --json`` (restitution,
    contact_time_s, max_overlap_m, max_force_n, hertz, dissipation, ...).
    """
    return Result(_json.loads(_native.impact_json(**options)))


def restitution(
    material="aluminium",
    target="plate",
    betas=(0.0005, 0.001, 0.002, 0.003, 0.005, 0.01, 0.02, 0.05, 0.1),
    speed=0.1,
    damping="paper",
):
    """Restitution against beta (the paper's Fig. 8), like ``grainfall restitution``.

    ``material``: "aluminium", "steel", "all" or a Material; ``target``: "plate", "sphere" or
    "all". Returns a list of impact Results (one per material, target and beta, in that
    nesting order), each with ``damping`` added.
    """
    if isinstance(material, str) and material == "all":
        materials = ["aluminium", "steel"]
    else:
        materials = [material]
    targets = ["plate", "sphere"] if target == "all" else [target]
    betas = sorted(set(float(b) for b in betas))
    if not betas:
        raise ValueError("betas: give at least one value")
    rows = []
    for m in materials:
        for t in targets:
            for b in betas:
                d = _json.loads(
                    _native.impact_json(
                        material=m, target=t, speed=speed, beta=b, damping=damping
                    )
                )
                d["damping"] = damping
                rows.append(Result(d))
    return rows


def prepare(scenario=None, threads=None):
    """Prepares a sample (the study's phases 1-2) and returns it as a Sample.

    ``scenario``: a scenario TOML path, "paper:SA", "paper:SS", a paper test ("paper:TA3b"),
    or None for the built-in default (the paper's aluminium sample: minutes to hours).
    """
    return _native.prepare(
        None if scenario is None else str(scenario), threads=threads
    )


def drop(sample, beta=None, h0_mm=None, damping=None, dt_fraction=None, threads=None,
         name=None, **contact):
    """Drops a prepared sample like ``grainfall drop`` (the options override its scenario).

    ``contact`` takes the contact sub-models of ``grainfall drop``: ``tangential``
    (mindlin, mindlin_rescale, mindlin/force, mindlin_rescale/force), ``tangential_damping``
    (none, x_gammat, tsuji) with ``x_gammat``, ``tangential_beta`` or
    ``tangential_restitution``, ``rolling`` (none, constant-torque) and ``rolling_friction``.

    Returns a Result with the fields of the drop's summary (h_f_mm, packing_fraction,
    first_floor_contact_s, ...); its ``simulation`` attribute is not a field: use
    ``drop_with_state`` to get the final state too.
    """
    return drop_with_state(sample, beta, h0_mm, damping, dt_fraction, threads, name,
                           **contact)[0]


def drop_with_state(sample, beta=None, h0_mm=None, damping=None, dt_fraction=None,
                    threads=None, name=None, **contact):
    """Like ``drop``, returning (Result, final Simulation)."""
    js, sim = _native.drop_json(
        sample,
        beta=beta,
        h0_mm=h0_mm,
        damping=damping,
        dt_fraction=dt_fraction,
        threads=threads,
        name=name,
        **contact,
    )
    return Result(_json.loads(js)), sim
