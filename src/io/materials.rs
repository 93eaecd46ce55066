//! A scenario's materials by name (`[[materials]]`, the presets), its wall material, its
//! `[[pairs]]` and its size distribution, resolved into the engine's typed settings.
//!
//! The material table's order is fixed by the file: the spheres' materials in the order the
//! particles name them (the first is index 0), then the wall's material where it is none of
//! them. Errors name the field as `materials[k].key`, `pairs[k].key` or
//! `particles.sieve[k].key` (0-based k), which [`locate_entry`] turns into a line.

use crate::error::ValidationError;
use crate::io::scenario::Scenario;
use crate::material::{Material, PairOverride};
use crate::psd::{Component, SizeLaw};
use crate::walls::WallMaterial;

type VResult<T> = Result<T, Box<ValidationError>>;

fn bad<T>(field: &str, value: impl std::fmt::Display, allowed: &str) -> VResult<T> {
    Err(Box::new(ValidationError::range(field, value, allowed)))
}

/// A scenario's materials, wall, pairs and size distribution, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialTable {
    /// The materials by index (spheres' first, then the wall's), with the drop's friction.
    pub materials: Vec<Material>,
    /// How many of `materials` the spheres use (the first ones).
    pub sphere_materials: usize,
    /// What the walls are made of.
    pub wall: WallMaterial,
    /// The size distribution's components (empty: `radius_mm` and `radius_spread`).
    pub components: Vec<Component>,
    /// The `[[pairs]]` overrides, each with its restitution (to be turned into a beta) where
    /// it gives one instead of a beta.
    pub pairs: Vec<(PairOverride, Option<f64>)>,
}

impl MaterialTable {
    /// The materials' names, by index.
    pub fn names(&self) -> Vec<String> {
        self.materials.iter().map(|m| m.name.clone()).collect()
    }
}

/// Whether `sc` uses anything of this module (named materials, a named wall, pairs or a size
/// distribution). A scenario that does not is run exactly as before they existed.
pub fn is_extended(sc: &Scenario) -> bool {
    let p = &sc.particles;
    !sc.materials.is_empty()
        || !sc.pairs.is_empty()
        || p.material.is_some()
        || p.distribution.is_some()
        || !p.sieve.is_empty()
        || !p.blend.is_empty()
        || !p.types.is_empty()
        || !matches!(sc.container.wall.as_str(), "same" | "rigid")
}

/// The material of a `[[materials]]` entry (`k` its index, for errors).
fn entry_material(sc: &Scenario, k: usize) -> VResult<Material> {
    let e = &sc.materials[k];
    let f = |key: &str| format!("materials[{k}].{key}");
    let base = match &e.preset {
        Some(p) => Some(Material::by_name(p).ok_or_else(|| {
            Box::new(ValidationError::new(
                &f("preset"),
                p,
                "aluminium, steel",
                format!("unknown preset '{p}' (allowed: aluminium, steel)"),
            ))
        })?),
        None => None,
    };
    let need = |key: &str, v: Option<f64>, b: Option<f64>| -> VResult<f64> {
        v.or(b).ok_or_else(|| {
            Box::new(ValidationError::new(
                &f(key),
                "absent",
                "a value (or a preset)",
                format!("material '{}' needs {key} (or a preset)", e.name),
            ))
        })
    };
    let poisson = need("poisson", e.poisson, base.as_ref().map(|b| b.poisson))?;
    if !(poisson.is_finite() && poisson > -1.0 && poisson < 0.5) {
        return bad(&f("poisson"), poisson, "-1 < nu < 0.5");
    }
    let shear = match (e.youngs_modulus_pa, e.shear_modulus_pa) {
        (Some(y), None) => {
            if !(y.is_finite() && y > 0.0) {
                return bad(&f("youngs_modulus_pa"), y, "E > 0 Pa");
            }
            Material::shear_of_young(y, poisson)
        }
        (None, Some(g)) => g,
        (Some(_), Some(g)) => {
            return bad(
                &f("shear_modulus_pa"),
                g,
                "absent when youngs_modulus_pa is given (one of the two)",
            )
        }
        (None, None) => need(
            "youngs_modulus_pa",
            None,
            base.as_ref().map(|b| b.shear_modulus),
        )?,
    };
    let density = need(
        "density_kg_m3",
        e.density_kg_m3,
        base.as_ref().map(|b| b.density),
    )?;
    let friction = need("friction", e.friction, base.as_ref().map(|b| b.friction))?;
    let m = Material {
        name: e.name.clone(),
        shear_modulus: shear,
        poisson,
        density,
        friction,
        rolling_friction: e
            .rolling_friction
            .or(base.as_ref().map(|b| b.rolling_friction))
            .unwrap_or(0.0),
    };
    m.validate().map_err(|err| {
        let (key, value, allowed) = match &err {
            crate::Error::Param {
                field,
                value,
                allowed,
            } => (field.clone(), value.clone(), allowed.clone()),
            other => (String::new(), String::new(), other.to_string()),
        };
        let key = match key.as_str() {
            "shear_modulus" => "shear_modulus_pa",
            "density" => "density_kg_m3",
            k => k,
        };
        Box::new(ValidationError::range(&f(key), value, &allowed))
    })?;
    Ok(m)
}

/// The material named `name`: a `[[materials]]` entry, the `[material]` section's (by its
/// base name, when no entry has it) or a preset. `field` names the key that gave the name.
fn named(sc: &Scenario, name: &str, field: &str) -> VResult<Material> {
    if let Some(k) = sc.materials.iter().position(|e| e.name == name) {
        return entry_material(sc, k);
    }
    if sc.materials.is_empty() && name == sc.material.base {
        return sc.material().map_err(|e| {
            Box::new(ValidationError::range(
                "material.base",
                &sc.material.base,
                &e.to_string(),
            ))
        });
    }
    Material::by_name(name).ok_or_else(|| {
        let mut names: Vec<String> = sc.materials.iter().map(|e| e.name.clone()).collect();
        names.extend(["aluminium".into(), "steel".into()]);
        let allowed = names.join(", ");
        Box::new(ValidationError::new(
            field,
            name,
            &allowed,
            format!("unknown material '{name}' (allowed: {allowed})"),
        ))
    })
}

/// The law of a distribution keyword and its numbers (mm at this edge); `f` makes a field name.
fn law_of(
    f: &dyn Fn(&str) -> String,
    distribution: &str,
    d50_mm: Option<f64>,
    spread: Option<f64>,
    d_min_mm: Option<f64>,
    d_max_mm: Option<f64>,
) -> VResult<SizeLaw> {
    let need = |key: &str, v: Option<f64>| -> VResult<f64> {
        match v {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(x) => bad(&f(key), x, "> 0"),
            None => Err(Box::new(ValidationError::new(
                &f(key),
                "absent",
                "a value",
                format!("distribution '{distribution}' needs {key}"),
            ))),
        }
    };
    let law = match distribution {
        "single" => SizeLaw::Single {
            d: need("d50_mm", d50_mm)? * 1e-3,
        },
        "uniform" => SizeLaw::Uniform {
            lo: need("d_min_mm", d_min_mm)? * 1e-3,
            hi: need("d_max_mm", d_max_mm)? * 1e-3,
        },
        "normal" => {
            let (d50, s) = (need("d50_mm", d50_mm)?, need("spread", spread)?);
            if s >= 1.0 / 3.0 && d_min_mm.is_none() {
                return bad(
                    &f("spread"),
                    s,
                    "< 1/3 without d_min_mm (the default lower limit d50 (1 - 3 spread) must be > 0)",
                );
            }
            SizeLaw::Normal {
                d50: d50 * 1e-3,
                sd: s * d50 * 1e-3,
                lo: d_min_mm.unwrap_or(d50 * (1.0 - 3.0 * s)) * 1e-3,
                hi: d_max_mm.unwrap_or(d50 * (1.0 + 3.0 * s)) * 1e-3,
            }
        }
        "lognormal" => {
            let (d50, s) = (need("d50_mm", d50_mm)?, need("spread", spread)?);
            SizeLaw::LogNormal {
                d50: d50 * 1e-3,
                sigma: s,
                lo: d_min_mm.unwrap_or(d50 * (-3.0 * s).exp()) * 1e-3,
                hi: d_max_mm.unwrap_or(d50 * (3.0 * s).exp()) * 1e-3,
            }
        }
        other => {
            return Err(Box::new(ValidationError::new(
                &f("distribution"),
                other,
                "single, uniform, normal, lognormal",
                format!(
                    "'{other}' is not a distribution (allowed: single, uniform, normal, lognormal)"
                ),
            )))
        }
    };
    crate::psd::check_law(&law).map_err(|e| match e {
        crate::Error::Param {
            field,
            value,
            allowed,
        } => Box::new(ValidationError::range(&f(&field), value, &allowed)),
        other => Box::new(ValidationError::range(
            &f("distribution"),
            distribution,
            &other.to_string(),
        )),
    })?;
    Ok(law)
}

/// Resolves `sc`'s materials, wall, pairs and distribution (see the module's comment).
pub fn material_table(sc: &Scenario) -> VResult<MaterialTable> {
    for (k, e) in sc.materials.iter().enumerate() {
        if e.name.trim().is_empty() || matches!(e.name.as_str(), "same" | "rigid") {
            return bad(
                &format!("materials[{k}].name"),
                &e.name,
                "a name other than '', same and rigid",
            );
        }
        if sc.materials[..k].iter().any(|o| o.name == e.name) {
            return bad(
                &format!("materials[{k}].name"),
                &e.name,
                "a name no other [[materials]] entry has",
            );
        }
        entry_material(sc, k)?;
    }
    let p = &sc.particles;
    let default_name = p
        .material
        .clone()
        .or_else(|| sc.materials.first().map(|e| e.name.clone()))
        .unwrap_or_else(|| sc.material.base.clone());
    let default_field = if p.material.is_some() {
        "particles.material"
    } else if sc.materials.is_empty() {
        "material.base"
    } else {
        "materials[0].name"
    };
    let mut materials: Vec<Material> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    let mut index_of = |names: &mut Vec<String>, name: &str, field: &str| -> VResult<u16> {
        if let Some(i) = names.iter().position(|n| n == name) {
            return Ok(i as u16);
        }
        materials.push(named(sc, name, field)?);
        names.push(name.to_string());
        Ok((names.len() - 1) as u16)
    };
    if !p.types.is_empty() {
        if p.material.is_some() {
            return bad(
                "particles.material",
                p.material.as_deref().unwrap_or_default(),
                "absent when particles.types is given (the types name the materials)",
            );
        }
        if p.distribution.is_some() || !p.sieve.is_empty() || !p.blend.is_empty() {
            return bad(
                "particles.types",
                format!("{:?}", p.types),
                "absent with a distribution, sieve or blend (an imported packing gives the sizes)",
            );
        }
        for (k, name) in p.types.iter().enumerate() {
            let field = format!("particles.types[{k}]");
            if p.types[..k].contains(name) {
                return bad(&field, name, "a name no other type has");
            }
            index_of(&mut names, name, &field)?;
        }
    }
    let mut components = Vec::new();
    let sources = [
        p.distribution.is_some(),
        !p.sieve.is_empty(),
        !p.blend.is_empty(),
    ];
    if sources.iter().filter(|&&x| x).count() > 1 {
        return bad(
            "particles.sieve",
            "given with another distribution",
            "one of distribution, sieve, blend",
        );
    }
    if let Some(d) = &p.distribution {
        let m = index_of(&mut names, &default_name, default_field)?;
        let f = |key: &str| format!("particles.{key}");
        let law = law_of(&f, d, p.d50_mm, p.spread, p.d_min_mm, p.d_max_mm)?;
        components.push(Component {
            material: m,
            law,
            mass_fraction: 1.0,
        });
    } else {
        // A single material's first, so that it is index 0 even when sieve rows name others.
        if p.sieve.is_empty() && p.blend.is_empty() && p.types.is_empty() {
            index_of(&mut names, &default_name, default_field)?;
        }
        for (k, r) in p.sieve.iter().enumerate() {
            let f = |key: &str| format!("particles.sieve[{k}].{key}");
            let name = r.material.clone().unwrap_or_else(|| default_name.clone());
            let m = index_of(&mut names, &name, &f("material"))?;
            let law = law_of(
                &f,
                "uniform",
                None,
                None,
                Some(r.d_min_mm),
                Some(r.d_max_mm),
            )?;
            if r.d_max_mm <= r.d_min_mm {
                return bad(&f("d_max_mm"), r.d_max_mm, "> d_min_mm");
            }
            if !(r.mass_fraction.is_finite() && r.mass_fraction > 0.0 && r.mass_fraction <= 1.0) {
                return bad(&f("mass_fraction"), r.mass_fraction, "0 < fraction <= 1");
            }
            components.push(Component {
                material: m,
                law,
                mass_fraction: r.mass_fraction,
            });
        }
        for (k, r) in p.blend.iter().enumerate() {
            let f = |key: &str| format!("particles.blend[{k}].{key}");
            let m = index_of(&mut names, &r.material, &f("material"))?;
            let law = law_of(
                &f,
                &r.distribution,
                r.d50_mm,
                r.spread,
                r.d_min_mm,
                r.d_max_mm,
            )?;
            if !(r.mass_fraction.is_finite() && r.mass_fraction > 0.0 && r.mass_fraction <= 1.0) {
                return bad(&f("mass_fraction"), r.mass_fraction, "0 < fraction <= 1");
            }
            components.push(Component {
                material: m,
                law,
                mass_fraction: r.mass_fraction,
            });
        }
        // Labs round their fractions: a table that sums to 1 within 0.01 is taken, rescaled.
        let sum: f64 = components.iter().map(|c| c.mass_fraction).sum();
        if !components.is_empty() {
            if (sum - 1.0).abs() > 0.01 {
                let key = if p.sieve.is_empty() { "blend" } else { "sieve" };
                return bad(
                    &format!("particles.{key}"),
                    format!("mass fractions summing to {sum}"),
                    "fractions summing to 1 (within 0.01)",
                );
            }
            for c in &mut components {
                c.mass_fraction /= sum;
            }
        }
    }
    let sphere_materials = names.len();
    let wall = match sc.container.wall.as_str() {
        "same" => WallMaterial::SameAsParticle,
        "rigid" => WallMaterial::Rigid,
        name => WallMaterial::Material(index_of(&mut names, name, "container.wall")?),
    };
    let mut pairs = Vec::new();
    for (k, e) in sc.pairs.iter().enumerate() {
        let f = |key: &str| format!("pairs[{k}].{key}");
        if e.materials.len() != 2 {
            return bad(
                &f("materials"),
                format!("{} names", e.materials.len()),
                "two material names",
            );
        }
        let a = names.iter().position(|n| *n == e.materials[0]);
        let b = names.iter().position(|n| *n == e.materials[1]);
        let (Some(a), Some(b)) = (a, b) else {
            let allowed = names.join(", ");
            return Err(Box::new(ValidationError::new(
                &f("materials"),
                format!("{:?}", e.materials),
                &allowed,
                format!(
                    "{:?} is not a pair of the sample's materials (allowed: {allowed})",
                    e.materials
                ),
            )));
        };
        if let Some(mu) = e.friction {
            if !(mu.is_finite() && mu >= 0.0) {
                return bad(&f("friction"), mu, ">= 0");
            }
        }
        if let Some(b) = e.beta {
            if !(b.is_finite() && (0.0..=1.0).contains(&b)) {
                return bad(&f("beta"), b, "0 <= beta <= 1");
            }
            if e.restitution.is_some() {
                return bad(
                    &f("beta"),
                    b,
                    "absent when restitution is given (one of the two)",
                );
            }
        }
        if let Some(r) = e.restitution {
            if !(r.is_finite() && r > 0.0 && r <= 1.0) {
                return bad(&f("restitution"), r, "0 < e <= 1");
            }
        }
        let dashpot = crate::contact::DampingModel::from_name(&sc.physics.damping, 0.0)
            .map(|d| d.contact_dashpot().is_some())
            .unwrap_or(false);
        if (e.beta.is_some() || e.restitution.is_some()) && !dashpot {
            let key = if e.beta.is_some() {
                "beta"
            } else {
                "restitution"
            };
            return bad(
                &f(key),
                e.beta.or(e.restitution).unwrap_or_default(),
                "absent unless physics.damping is a contact dashpot (tsuji, tsuji-particle-mass): the paper's damping has no per-pair beta",
            );
        }
        if sc.pairs[..k].iter().any(|o| {
            let (x, y) = (&o.materials, &e.materials);
            x.len() == 2 && ((x[0] == y[0] && x[1] == y[1]) || (x[0] == y[1] && x[1] == y[0]))
        }) {
            return bad(
                &f("materials"),
                format!("{:?}", e.materials),
                "a pair no other [[pairs]] entry has",
            );
        }
        pairs.push((
            PairOverride {
                materials: [a as u16, b as u16],
                friction: e.friction,
                beta: e.beta,
            },
            e.restitution,
        ));
    }
    Ok(MaterialTable {
        materials,
        sphere_materials,
        wall,
        components,
        pairs,
    })
}

/// Line (1-based) of a field `name[k].key` in `text`: the `key` of the k-th `[[name]]` table,
/// or of the k-th inline table of the array `key` of `[section]` for `section.array[k].key`.
pub fn locate_entry(text: &str, field: &str) -> Option<usize> {
    let (head, key) = field.rsplit_once('.')?;
    let (path, k) = head.strip_suffix(']')?.rsplit_once('[')?;
    let k: usize = k.parse().ok()?;
    let lines: Vec<&str> = text.lines().collect();
    match path.split_once('.') {
        None => {
            // `[[path]]` tables: the k-th header, then the key before the next header.
            let header = format!("[[{path}]]");
            let start = lines
                .iter()
                .enumerate()
                .filter(|(_, l)| l.trim() == header)
                .nth(k)?
                .0;
            for (i, l) in lines.iter().enumerate().skip(start + 1) {
                let t = l.trim();
                if t.starts_with('[') {
                    break;
                }
                if t.split_once('=').is_some_and(|(lhs, _)| lhs.trim() == key) {
                    return Some(i + 1);
                }
            }
            Some(start + 1)
        }
        Some((section, array)) => {
            // An inline array of tables: the line of the k-th `{` after `array =`.
            let at = crate::io::scenario::locate(text, &format!("{section}.{array}"))?;
            let mut seen = 0;
            for (i, l) in lines.iter().enumerate().skip(at - 1) {
                let opens = l.matches('{').count();
                if seen + opens > k {
                    return Some(i + 1);
                }
                seen += opens;
            }
            Some(at)
        }
    }
}
