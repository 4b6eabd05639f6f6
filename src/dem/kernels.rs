//! The dipole pair loops, written for the vectoriser.
//!
//! Each particle gathers the force of its neighbours in `LANES` independent accumulators,
//! summed at the end in a fixed order. The arithmetic per lane is the same whether the compiler
//! emits AVX-512, AVX2 or scalar code (Rust does not contract a·b + c into an FMA), so the result
//! is bit for bit the same on every x86-64 and for every thread count; the wider units only run
//! it faster. Entry points pick the widest unit the CPU has at run time.

use super::dipole::MU0_4PI;
use super::particles::Vec3;

const LANES: usize = 8;

/// Positions, signed moments along the common direction, and cutoff for the parallel kernel.
pub struct Parallel<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    /// Signed moment magnitude along `e`, A·m².
    pub m: &'a [f64],
    pub e: Vec3,
    /// Squared cutoff, m² (∞ for all pairs).
    pub rc2: f64,
    /// Periodic box lengths on each axis (0: not periodic).
    pub period: Vec3,
}

/// General moments (the mutual model).
pub struct General<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    pub mx: &'a [f64],
    pub my: &'a [f64],
    pub mz: &'a [f64],
    pub rc2: f64,
    pub period: Vec3,
}

#[inline(always)]
fn image(d: f64, l: f64) -> f64 {
    if l > 0.0 { d - l * (d / l).round() } else { d }
}

/// Which j a row visits: a neighbour list or every particle but i.
#[derive(Clone, Copy)]
pub enum Row<'a> {
    List(&'a [u32]),
    All(usize),
}

#[inline(always)]
fn parallel_row_impl(k: &Parallel, i: usize, row: Row) -> Vec3 {
    let (xi, yi, zi, mi) = (k.x[i], k.y[i], k.z[i], k.m[i]);
    let c0 = 3.0 * MU0_4PI * mi;
    let [ex, ey, ez] = k.e;
    let mut ax = [0.0; LANES];
    let mut ay = [0.0; LANES];
    let mut az = [0.0; LANES];
    let term = |j: usize, w: f64, l: usize, ax: &mut [f64; LANES], ay: &mut [f64; LANES], az: &mut [f64; LANES]| {
        let dx = image(xi - k.x[j], k.period[0]);
        let dy = image(yi - k.y[j], k.period[1]);
        let dz = image(zi - k.z[j], k.period[2]);
        let r2 = dx * dx + dy * dy + dz * dz;
        let keep = if r2 < k.rc2 && w > 0.0 { 1.0 } else { 0.0 };
        let r2s = if keep > 0.0 { r2 } else { 1.0 };
        let inv_r2 = 1.0 / r2s;
        let inv_r5 = inv_r2 * inv_r2 / r2s.sqrt();
        let s = dx * ex + dy * ey + dz * ez;
        let c = keep * c0 * k.m[j] * inv_r5;
        let radial = 1.0 - 5.0 * s * s * inv_r2;
        let two_s = 2.0 * s;
        ax[l] += c * (two_s * ex + radial * dx);
        ay[l] += c * (two_s * ey + radial * dy);
        az[l] += c * (two_s * ez + radial * dz);
    };
    match row {
        Row::List(js) => {
            let mut chunks = js.chunks_exact(LANES);
            for ch in &mut chunks {
                for l in 0..LANES {
                    term(ch[l] as usize, 1.0, l, &mut ax, &mut ay, &mut az);
                }
            }
            for (l, &j) in chunks.remainder().iter().enumerate() {
                term(j as usize, 1.0, l, &mut ax, &mut ay, &mut az);
            }
        }
        Row::All(n) => {
            let full = n / LANES * LANES;
            for base in (0..full).step_by(LANES) {
                for l in 0..LANES {
                    let j = base + l;
                    term(j, if j == i { 0.0 } else { 1.0 }, l, &mut ax, &mut ay, &mut az);
                }
            }
            for (l, j) in (full..n).enumerate() {
                term(j, if j == i { 0.0 } else { 1.0 }, l, &mut ax, &mut ay, &mut az);
            }
        }
    }
    [reduce(&ax), reduce(&ay), reduce(&az)]
}

#[inline(always)]
fn reduce(a: &[f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

#[inline(always)]
fn general_row_impl(k: &General, i: usize, row: Row, want_field: bool) -> Vec3 {
    let (xi, yi, zi) = (k.x[i], k.y[i], k.z[i]);
    let (mix, miy, miz) = (k.mx[i], k.my[i], k.mz[i]);
    let mut ax = [0.0; LANES];
    let mut ay = [0.0; LANES];
    let mut az = [0.0; LANES];
    let term = |j: usize, w: f64, l: usize, ax: &mut [f64; LANES], ay: &mut [f64; LANES], az: &mut [f64; LANES]| {
        let dx = image(xi - k.x[j], k.period[0]);
        let dy = image(yi - k.y[j], k.period[1]);
        let dz = image(zi - k.z[j], k.period[2]);
        let r2 = dx * dx + dy * dy + dz * dz;
        let keep = if r2 < k.rc2 && w > 0.0 { 1.0 } else { 0.0 };
        let r2s = if keep > 0.0 { r2 } else { 1.0 };
        let inv_r2 = 1.0 / r2s;
        let inv_r = 1.0 / r2s.sqrt();
        let (mjx, mjy, mjz) = (k.mx[j], k.my[j], k.mz[j]);
        let mjr = mjx * dx + mjy * dy + mjz * dz;
        if want_field {
            // H = (1/4π)(3 (mⱼ·r) r / r⁵ − mⱼ / r³)
            let c = keep * inv_r2 * inv_r / (4.0 * std::f64::consts::PI);
            let s = 3.0 * mjr * inv_r2;
            ax[l] += c * (s * dx - mjx);
            ay[l] += c * (s * dy - mjy);
            az[l] += c * (s * dz - mjz);
        } else {
            let mir = mix * dx + miy * dy + miz * dz;
            let mij = mix * mjx + miy * mjy + miz * mjz;
            let c = keep * 3.0 * MU0_4PI * inv_r2 * inv_r2 * inv_r;
            let radial = mij - 5.0 * mir * mjr * inv_r2;
            ax[l] += c * (mir * mjx + mjr * mix + radial * dx);
            ay[l] += c * (mir * mjy + mjr * miy + radial * dy);
            az[l] += c * (mir * mjz + mjr * miz + radial * dz);
        }
    };
    match row {
        Row::List(js) => {
            let mut chunks = js.chunks_exact(LANES);
            for ch in &mut chunks {
                for l in 0..LANES {
                    term(ch[l] as usize, 1.0, l, &mut ax, &mut ay, &mut az);
                }
            }
            for (l, &j) in chunks.remainder().iter().enumerate() {
                term(j as usize, 1.0, l, &mut ax, &mut ay, &mut az);
            }
        }
        Row::All(n) => {
            let full = n / LANES * LANES;
            for base in (0..full).step_by(LANES) {
                for l in 0..LANES {
                    let j = base + l;
                    term(j, if j == i { 0.0 } else { 1.0 }, l, &mut ax, &mut ay, &mut az);
                }
            }
            for (l, j) in (full..n).enumerate() {
                term(j, if j == i { 0.0 } else { 1.0 }, l, &mut ax, &mut ay, &mut az);
            }
        }
    }
    [reduce(&ax), reduce(&ay), reduce(&az)]
}

macro_rules! dispatch {
    ($name:ident, $impl:ident, ($($arg:ident: $ty:ty),*)) => {
        /// Runs the row kernel with the widest vector unit available (same result on all).
        pub fn $name($($arg: $ty),*) -> Vec3 {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx2,fma")]
                fn wide($($arg: $ty),*) -> Vec3 { $impl($($arg),*) }
                #[target_feature(enable = "avx2,fma")]
                fn mid($($arg: $ty),*) -> Vec3 { $impl($($arg),*) }
                if std::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has the features `wide` was compiled for.
                    return unsafe { wide($($arg),*) };
                }
                if std::is_x86_feature_detected!("avx2") {
                    // SAFETY: as above, for `mid`.
                    return unsafe { mid($($arg),*) };
                }
            }
            $impl($($arg),*)
        }
    };
}

dispatch!(parallel_row, parallel_row_impl, (k: &Parallel, i: usize, row: Row));
dispatch!(general_row, general_row_impl, (k: &General, i: usize, row: Row, want_field: bool));
