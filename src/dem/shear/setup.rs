//! A sheared scene's start: two rough walls, each a square layer of spheres in contact (spacing
//! L/⌊L/2R⌋ ≥ 2R on each periodic axis), and the mobile spheres between them placed at random
//! to the scene's volume fraction.
//!
//! Random sequential insertion jams near a solid fraction of 0.38 and slows long before, so
//! the mobile spheres are inserted at a smaller radius (that of a fraction of 0.2, where
//! insertion takes a few draws a sphere), grown to their radius, and pushed apart pair by pair
//! (each overlapping pair separated along its line of centres to 2R(1 + 10⁻³), all pairs at
//! once, kept inside the gap) until none overlaps. A fraction of 0.35 — MR fluids reach
//! about 0.4 — takes a few tens of sweeps. Every draw comes from the scene's seed.

use super::ShearSpec;
use crate::dem::model::particles::{Faces, Particles, SimBox, Vec3, sphere_volume};
use crate::dem::neighbor::placing::PlacingGrid;
use crate::dem::scene::{Scene, Start, random_insertion};
use crate::dem::system::{HeldLayers, System};
use crate::error::{Error, Result};

/// The solid fraction up to which the mobile spheres are inserted at their own radius.
const INSERT_FRACTION: f64 = 0.2;
/// Sweeps of pushing apart before the insertion gives up.
const MAX_SWEEPS: usize = 20_000;

/// The start of `scene` (its `[shear]` given): the particles, bottom layer first, then the top
/// layer, then the mobile spheres; and each sphere's layer (0 mobile, 1 bottom, 2 top).
pub fn start(scene: &Scene, spec: &ShearSpec, seed: Option<u64>) -> Result<(Particles, Vec<u8>)> {
    let Start::Random { count, seed: scene_seed } = scene.start else {
        return Err(Error::input(&scene.path, "particles: a sheared scene starts from a random insertion"));
    };
    let seed = seed.unwrap_or(scene_seed);
    let r = scene.radius;
    let sbox = &scene.sbox;
    let (zb, zt) = spec.layer_planes(sbox, r);
    let tangential: Vec<usize> = (0..3).filter(|&k| k != spec.normal).collect();
    let (a, b) = (tangential[0], tangential[1]);
    let cells = |k: usize| ((sbox.length(k) / (2.0 * r)).floor() as usize).max(1);
    let (na, nb) = (cells(a), cells(b));
    let (sa, sb) = (sbox.length(a) / na as f64, sbox.length(b) / nb as f64);
    let mut pos: Vec<Vec3> = Vec::new();
    let mut layer: Vec<u8> = Vec::new();
    for (l, z) in [(1u8, zb), (2u8, zt)] {
        for i in 0..na {
            for j in 0..nb {
                let mut p = [0.0; 3];
                p[a] = sbox.lo[a] + (i as f64 + 0.5) * sa;
                p[b] = sbox.lo[b] + (j as f64 + 0.5) * sb;
                p[spec.normal] = z;
                pos.push(p);
                layer.push(l);
            }
        }
    }
    let mobile = mobile_start(sbox, spec, r, count, seed).map_err(|m| Error::input(&scene.path, m))?;
    layer.extend(std::iter::repeat_n(0u8, mobile.len()));
    pos.extend(mobile);
    Ok((Particles::new(&pos, &vec![r; pos.len()], scene.density), layer))
}

/// The system of a sheared scene at its start, the layers held at rest.
pub fn build(scene: &Scene, spec: &ShearSpec, seed: Option<u64>) -> Result<System> {
    let (p, layer) = start(scene, spec, seed)?;
    build_from(scene, spec, p, layer)
}

/// The sheared system of a start [`start`] made (`layer`: 0 mobile, 1 bottom, 2 top).
pub fn build_from(scene: &Scene, spec: &ShearSpec, p: Particles, layer: Vec<u8>) -> Result<System> {
    let mut sys = System::new(p, scene.sbox, scene.inter.clone())
        .map_err(|e| Error::solver(format!("{}: the moments at the start", scene.path.display()), e))?;
    sys.set_chatter_band(scene.chatter_band());
    let (zb, zt) = spec.layer_planes(&scene.sbox, scene.radius);
    let mut held = HeldLayers::new(layer, spec.axis, spec.normal, zb, zt);
    held.affine_drag = spec.affine_drag;
    sys.hold(Some(held));
    Ok(sys)
}

/// The sheared step that `mrbench bench dem` and the criterion bench `dem_sheared_2353` time:
/// a sheared scene read with the velocity-Verlet integrator, its start from the scene's seed
/// (one start for every repeat, and for LAMMPS' deck), and its shear rate.
pub struct StepBench {
    pub scene: Scene,
    pub spec: ShearSpec,
    /// The top layer's shear rate, 1/s.
    pub rate: f64,
    /// The start ([`start`]): the particles and each sphere's layer.
    pub p: Particles,
    pub layer: Vec<u8>,
}

impl StepBench {
    /// The scene at `path`, which must have a `[shear]` table that shears at a rate.
    pub fn read(path: &std::path::Path) -> Result<StepBench> {
        let mut scene = Scene::read(path)?;
        scene.integrator = crate::dem::scene::IntegratorKind::Verlet;
        let spec = scene.shear.ok_or_else(|| Error::input(path, "the sheared bench scene has no [shear] table"))?;
        let super::Protocol::Rate { rate } = spec.protocol else {
            return Err(Error::input(path, "the sheared bench scene shears at a rate"));
        };
        let (p, layer) = start(&scene, &spec, scene.seed())?;
        Ok(StepBench { scene, spec, rate, p, layer })
    }

    /// A system at the start with the top layer moving at the rate times the gap and its forces
    /// computed, ready for velocity-Verlet steps.
    pub fn system(&self) -> Result<System> {
        use crate::dem::integrate::{Integrator, VelocityVerlet};
        let mut sys = build_from(&self.scene, &self.spec, self.p.clone(), self.layer.clone())?;
        let held = sys.held.as_mut().expect("build_from holds the layers");
        let gap = held.gap();
        held.set_top_velocity(self.rate * gap, &mut sys.p);
        sys.compute_forces(VelocityVerlet.terms())
            .map_err(|e| Error::solver(format!("{}: the sheared step's first forces", self.scene.path.display()), e))?;
        Ok(sys)
    }
}

/// `count` spheres of radius `r` between the layers (centres at least 2r from each layer's
/// plane), none overlapping, drawn from `seed` (see the module's doc).
pub fn mobile_start(sbox: &SimBox, spec: &ShearSpec, r: f64, count: usize, seed: u64) -> std::result::Result<Vec<Vec3>, String> {
    let (zb, zt) = spec.layer_planes(sbox, r);
    let (lo, hi) = (zb + 2.0 * r, zt - 2.0 * r);
    // the box of the centres, as random insertion takes it: walls one radius outside them
    let mut inner = *sbox;
    inner.lo[spec.normal] = lo - r;
    inner.hi[spec.normal] = hi + r;
    inner.faces[spec.normal] = Faces::Walls;
    let free = inner.volume();
    let fraction = count as f64 * sphere_volume(r) / free;
    let r0 = if fraction > INSERT_FRACTION { r * (INSERT_FRACTION / fraction).cbrt() } else { r };
    let mut inner0 = inner;
    inner0.lo[spec.normal] = lo - r0;
    inner0.hi[spec.normal] = hi + r0;
    let mut x = random_insertion(&inner0, r0, count, seed).map_err(|e| {
        format!(
            "particles: {count} spheres between the layers (solid fraction {fraction:.3} of the space their centres reach): {e}"
        )
    })?;
    if r0 < r {
        push_apart(&mut x, &inner, spec.normal, r, (lo, hi))?;
    }
    Ok(x)
}

/// Separate overlapping spheres of radius `r` until none overlaps (see the module's doc),
/// centres kept within `range` along `normal`.
fn push_apart(x: &mut [Vec3], sbox: &SimBox, normal: usize, r: f64, range: (f64, f64)) -> std::result::Result<(), String> {
    let d = 2.0 * r;
    let target = d * (1.0 + 1e-3);
    let mut grid = PlacingGrid::new(sbox, d);
    let mut moves = vec![[0.0f64; 3]; x.len()];
    for _ in 0..MAX_SWEEPS {
        grid.clear();
        for (i, p) in x.iter().enumerate() {
            grid.insert(p, i as u32);
        }
        moves.iter_mut().for_each(|m| *m = [0.0; 3]);
        let mut overlaps = 0usize;
        for (i, p) in x.iter().enumerate() {
            grid.each_near(p, |j| {
                let j = j as usize;
                if j <= i {
                    return true;
                }
                let dx: Vec3 = std::array::from_fn(|k| sbox.wrap_delta(k, p[k] - x[j][k]));
                let dist = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
                if dist < d {
                    overlaps += 1;
                    // coincident centres part along the normal
                    let e = if dist > 0.0 { dx.map(|v| v / dist) } else { std::array::from_fn(|k| (k == normal) as u8 as f64) };
                    let s = 0.5 * (target - dist);
                    for k in 0..3 {
                        moves[i][k] += s * e[k];
                        moves[j][k] -= s * e[k];
                    }
                }
                true
            });
        }
        if overlaps == 0 {
            return Ok(());
        }
        for (p, m) in x.iter_mut().zip(&moves) {
            for k in 0..3 {
                p[k] = if k == normal { (p[k] + m[k]).clamp(range.0, range.1) } else { sbox.wrap_position(k, p[k] + m[k]) };
            }
        }
    }
    Err(format!(
        "particles: the spheres between the layers still overlap after {MAX_SWEEPS} sweeps of pushing apart; lower the volume fraction"
    ))
}
