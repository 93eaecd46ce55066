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
    "calibrate",
    "__version__",
]

__version__ = _native.__version__


class Result:
    """A protocol's result: its fields (those of the CLI's JSON) as attributes.

    ``r.h_f_mm``, ``r["h_f_mm"]`` and ``"h_f_mm" in r`` read a field; nested objects (e.g.
    ``r.hertz``) are Results too; ``to_dict()`` gives the plain dict. Results are read-only.

    Parameters
    ----------
    d : dict
        The fields (copied).

    Raises
    ------
    AttributeError
        Reading a field the result does not have (the message lists the fields), or setting
        any attribute.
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
        """The field names (a dict keys view)."""
        return self._d.keys()

    def to_dict(self):
        """The fields as a plain dict (a deep copy): nested results are dicts too."""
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

    Every parameter is a keyword; the defaults are the CLI's.

    Parameters
    ----------
    material : str or Material, optional
        "aluminium" (default), "steel" or a Material.
    target : str, optional
        "plate" (default) or "sphere".
    speed : float, optional
        Impact speed, m/s (default 0.1).
    angle_deg : float, optional
        Incidence angle from the surface normal, degrees (default 0; < 90).
    spin_rad_s : float, optional
        Initial spin of the striker, rad/s (default 0; positive: backspin).
    beta : float, optional
        Damping ratio (default 0.002); not with restitution.
    restitution : float, optional
        A normal restitution to reach (0 < e <= 1), instead of beta: beta is found for it.
    damping : str, optional
        Damping model: "paper" (default), "paper-no-rotation", "tsuji",
        "tsuji-particle-mass" or "none".
    wall : str, optional
        Plate material: "same" (default, the sphere's) or "rigid".
    radius_mm : float, optional
        Sphere radius, mm (default 4).
    dt_s : float, optional
        Time step, s (default 1/500 of the Hertz contact time).
    shear_modulus_pa, youngs_modulus_pa : float, optional
        Override the material's shear modulus G or (instead) Young's modulus E, Pa.
    poisson : float, optional
        Override Poisson's ratio.
    density : float, optional
        Override the density, kg/m^3.
    friction : float, optional
        Override the sliding friction coefficient (>= 0).
    target_radius_mm : float, optional
        Sphere targets: the target's radius, mm (default the striker's).
    target_density : float, optional
        Sphere targets: the target's density, kg/m^3 (default the striker's).
    target_speed : float, optional
        Sphere targets: the target's speed towards the striker, m/s (default 0).
    target_spin_rad_s : float, optional
        Sphere targets: the target's initial spin, rad/s (default 0).
    target_fixed : bool, optional
        Sphere targets: hold the target fixed (default False).
    trace : bool, optional
        Keep the contact's time history in the result's ``trace`` (default False).
    tangential : str, optional
        Tangential law: "mindlin" (the paper's simplified Mindlin with Coulomb friction),
        "mindlin_rescale" (LAMMPS: the history rescaled as the contact shrinks),
        "mindlin/force", "mindlin_rescale/force" (the history kept as a force),
        "mindlin_deresiewicz" (micro-slip with Masing's rule, Thornton et al. 2011; not
        with rolling="sds") or "frictionless".
    tangential_damping : str, optional
        Tangential dashpot: "none" (the paper's law), "x_gammat" (LAMMPS: eta_t = x_gammat
        eta_n; needs damping="tsuji") or "tsuji" (EDEM: eta_t = 2 beta_t sqrt(m* k_t)).
    x_gammat : float, optional
        LAMMPS' eta_t / eta_n (>= 0, default 1), for tangential_damping="x_gammat".
    tangential_beta : float, optional
        beta_t of tangential_damping="tsuji" (0 <= beta_t <= 1; default: beta).
    tangential_restitution : float, optional
        Instead of tangential_beta, a tangential restitution e (0 < e <= 1).
    rolling : str, optional
        Rolling resistance: "none" (the paper's law), "constant-torque" (a torque
        mu_r R* F_n against the rolling) or "sds" (LAMMPS' spring-dashpot-slider).
    rolling_friction : float, optional
        Rolling friction mu_r (>= 0; default the material's, 0 for the paper's).
    k_roll : float, optional
        SDS rolling spring stiffness, N/m (> 0; needed by rolling="sds").
    gamma_roll : float, optional
        SDS rolling dashpot coefficient, N s/m (>= 0, default 0).

    Returns
    -------
    Result
        The fields of ``grainfall impact --json``: restitution, contact_time_s,
        max_overlap_m, max_force_n, hertz (the analytic values), dissipation, ...

    Raises
    ------
    ValueError
        A value out of range, an unknown keyword or name, or options that do not fit
        together (the message names them and what is allowed).
    RuntimeError
        The impact went unstable.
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

    Parameters
    ----------
    material : str or Material
        "aluminium" (default), "steel", "all" (both) or a Material.
    target : str
        "plate" (default), "sphere" or "all" (both).
    betas : iterable of float
        Damping ratios to try (0 <= beta <= 1; sorted, duplicates dropped).
    speed : float
        Impact speed, m/s (default 0.1).
    damping : str
        Damping model (default "paper").

    Returns
    -------
    list of Result
        One impact Result per material, target and beta (in that nesting order), each with
        ``damping`` added.

    Raises
    ------
    ValueError
        No betas, or a value out of range.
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
    """Prepares a sample (the study's phases 1-2: placement, growth, settling).

    Parameters
    ----------
    scenario : str or os.PathLike, optional
        A scenario TOML path, "paper:SA", "paper:SS", a paper test ("paper:TA3b"), or None
        for the built-in default (the paper's aluminium sample: minutes to hours).
        ``grainfall scenario init`` writes a complete file to start from.
    threads : int, optional
        Worker threads (0: automatic, one per 1000 spheres); results do not depend on it.

    Returns
    -------
    Sample
        The prepared sample: pass it to ``drop`` or save it with ``Sample.save``.

    Raises
    ------
    ValueError
        A bad scenario (the message names the file, line, field and allowed range).
    RuntimeError
        The preparation went unstable.
    KeyboardInterrupt
        Ctrl-C (checked about every 50 ms).
    """
    return _native.prepare(
        None if scenario is None else str(scenario), threads=threads
    )


def drop(sample, beta=None, h0_mm=None, damping=None, dt_fraction=None, threads=None,
         name=None, **contact):
    """Drops a prepared sample like ``grainfall drop``; the options override its scenario.

    The sample is lifted by h0 and released; the drop ends when the pile is at rest again.
    Every parameter left at None keeps the sample's scenario.

    Parameters
    ----------
    sample : Sample
        A prepared sample (``prepare`` or ``Sample.load``).
    beta : float, optional
        Damping ratio of the drop (0 <= beta <= 1; the paper's 0.0005 .. 0.005).
    h0_mm : float, optional
        Drop height h0: the lift of the sample's floor above the real floor, mm
        (0 ..= 100000).
    damping : str, optional
        Damping model: "paper", "paper-no-rotation", "tsuji", "tsuji-particle-mass" or
        "none".
    dt_fraction : float, optional
        Time step over the Rayleigh time (0 < f <= 1; the paper's 0.2).
    threads : int, optional
        Worker threads (0: automatic); results do not depend on it.
    name : str, optional
        The run's name (default: the sample's with beta and h0).
    tangential : str, optional
        Tangential law: "mindlin" (the paper's simplified Mindlin with Coulomb friction),
        "mindlin_rescale" (LAMMPS: the history rescaled as the contact shrinks),
        "mindlin/force", "mindlin_rescale/force" (the history kept as a force),
        "mindlin_deresiewicz" (micro-slip with Masing's rule, Thornton et al. 2011; not
        with rolling="sds") or "frictionless".
    tangential_damping : str, optional
        Tangential dashpot: "none" (the paper's law), "x_gammat" (LAMMPS: eta_t = x_gammat
        eta_n; needs damping="tsuji") or "tsuji" (EDEM: eta_t = 2 beta_t sqrt(m* k_t)).
    x_gammat : float, optional
        LAMMPS' eta_t / eta_n (>= 0, default 1), for tangential_damping="x_gammat".
    tangential_beta : float, optional
        beta_t of tangential_damping="tsuji" (0 <= beta_t <= 1; default: beta).
    tangential_restitution : float, optional
        Instead of tangential_beta, a tangential restitution e (0 < e <= 1).
    rolling : str, optional
        Rolling resistance: "none" (the paper's law), "constant-torque" (a torque
        mu_r R* F_n against the rolling) or "sds" (LAMMPS' spring-dashpot-slider).
    rolling_friction : float, optional
        Rolling friction mu_r (>= 0; default the material's, 0 for the paper's).
    k_roll : float, optional
        SDS rolling spring stiffness, N/m (> 0; needed by rolling="sds").
    gamma_roll : float, optional
        SDS rolling dashpot coefficient, N s/m (>= 0, default 0).

    Returns
    -------
    Result
        The fields of the drop's summary: h_f_mm and h_f_surface_mm (final height, mm, by
        both rules), packing_fraction, first_floor_contact_s, max_kinetic_j, steps, dt_s,
        reached_target, ... Use ``drop_with_state`` for the final state too.

    Raises
    ------
    ValueError
        A value out of range or an unknown keyword (the message names the field and the
        allowed range).
    RuntimeError
        The drop went unstable.
    KeyboardInterrupt
        Ctrl-C (checked about every 50 ms).
    """
    return drop_with_state(sample, beta, h0_mm, damping, dt_fraction, threads, name,
                           **contact)[0]


def drop_with_state(sample, beta=None, h0_mm=None, damping=None, dt_fraction=None,
                    threads=None, name=None, **contact):
    """Like ``drop``, and returns the final state too.

    Parameters
    ----------
    sample, beta, h0_mm, damping, dt_fraction, threads, name, **contact
        As ``drop``: sample a Sample, beta the damping ratio, h0_mm the drop height in mm,
        damping the model, dt_fraction dt over the Rayleigh time, threads, name, and the
        contact keywords tangential, tangential_damping, x_gammat, tangential_beta,
        tangential_restitution, rolling, rolling_friction, k_roll, gamma_roll.

    Returns
    -------
    tuple of (Result, Simulation)
        The drop's summary and the final state.

    Raises
    ------
    ValueError, RuntimeError, KeyboardInterrupt
        As ``drop``.
    """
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


def calibrate(folder, measured, priors):
    """The posterior of a calibration of several parameters, like ``grainfall calibrate --params``.

    Computes the posterior from the drops a folder holds (it runs none): the folder of a
    ``grainfall calibrate --params ... --out DIR`` run (its rounds' sweep in ``DIR/sweep``), or
    any sweep folder whose sweep file sets ``frictions`` (``rolling_frictions``) per beta.

    Parameters
    ----------
    folder : str or os.PathLike
        The calibration's ``--out`` folder, or a sweep folder.
    measured : str or os.PathLike
        Measured CSV: ``material,h0_mm,h_f_mm,sd_mm`` (mm), optionally with
        ``h_f_surface_mm,h_f_surface_sd_mm`` and ``packing_fraction,packing_fraction_sd``.
    priors : dict
        Per parameter (``"beta"``, ``"friction"``, ``"rolling_friction"``; dimensionless) its
        prior box: ``(lo, hi)`` uniform, ``(lo, hi, "log")`` log-uniform, or the command
        line's text ``"lo:hi"`` / ``"log:lo:hi"``.

    Returns
    -------
    dict
        ``names`` (list of the parameters, in the order beta, friction, rolling_friction), and
        numpy arrays in that order: ``mean`` (d,), ``sd`` (d,), ``ci68`` (d, 2), ``ci95``
        (d, 2), ``correlation`` (d, d; in the prior's coordinates, log beta for a log prior),
        ``samples`` (n, d; the simulated design points), ``weights`` (n,; their normalised
        likelihoods); ``drops`` (int), ``converged`` (bool: as the folder's posterior.json
        says) and ``notes`` (list of str: ridges and unconstrained parameters in words).

    Raises
    ------
    ValueError
        A bad prior, a missing or bad file, or a prior box that excludes every simulated point.
    """
    import numpy as np

    specs = []
    for name, box in dict(priors).items():
        if isinstance(box, str):
            specs.append(f"{name}={box}")
        else:
            box = tuple(box)
            if len(box) == 3 and box[2] == "log":
                specs.append(f"{name}=log:{float(box[0])!r}:{float(box[1])!r}")
            elif len(box) == 2:
                specs.append(f"{name}={float(box[0])!r}:{float(box[1])!r}")
            else:
                raise ValueError(
                    f"priors[{name!r}]: {box!r} (allowed: (lo, hi), (lo, hi, 'log'), 'lo:hi')"
                )
    d = _json.loads(_native.calibrate_json(str(folder), str(measured), specs))
    names = d["names"]
    par = d["parameters"]
    return {
        "names": names,
        "mean": np.array([par[n]["mean"] for n in names]),
        "sd": np.array([par[n]["sd"] for n in names]),
        "ci68": np.array([par[n]["ci68"] for n in names]),
        "ci95": np.array([par[n]["ci95"] for n in names]),
        "correlation": np.array(d["correlation"]),
        "samples": np.array([[s[n] for n in names] for s in d["samples"]]).reshape(-1, len(names)),
        "weights": np.array([s["weight"] for s in d["samples"]]),
        "drops": d["drops"],
        "converged": d["converged"],
        "notes": d["notes"],
    }
