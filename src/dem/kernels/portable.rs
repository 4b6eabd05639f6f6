use super::*;

#[inline(always)]
pub(super) fn image(d: f64, l: f64, inv_l: f64) -> f64 {
    // l = inv_l = 0 on a walled axis leaves d exactly as it is.
    d - l * (d * inv_l).round()
}

/// (L, 1/L) per axis for [`image`]; (0, 0) on a walled axis.
pub(super) fn images(period: Vec3) -> [(f64, f64); 3] {
    period.map(|l| if l > 0.0 { (l, 1.0 / l) } else { (0.0, 0.0) })
}

/// The lanes of a chunk: the separations `d` put to their minimum image (periodic axes), then
/// per lane r² (1 where the lane is left out) and a weight 1 or 0 — 1 for a real pair (w > 0)
/// with r > 0 and rin2 ≤ r² < rc2.
#[inline(always)]
pub(super) fn band<const PERIODIC: bool>(
    d: [&mut [f64; LANES]; 3],
    w: &[f64; LANES],
    rc2: f64,
    rin2: f64,
    img: [(f64, f64); 3],
) -> ([f64; LANES], [f64; LANES]) {
    let [dx, dy, dz] = d;
    let mut r2s = [0.0; LANES];
    let mut keep = [0.0; LANES];
    for l in 0..LANES {
        if PERIODIC {
            dx[l] = image(dx[l], img[0].0, img[0].1);
            dy[l] = image(dy[l], img[1].0, img[1].1);
            dz[l] = image(dz[l], img[2].0, img[2].1);
        }
        let r2 = dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l];
        let inside = (r2 < rc2) & (r2 >= rin2) & (r2 > 0.0) & (w[l] > 0.0);
        r2s[l] = if inside { r2 } else { 1.0 };
        keep[l] = if inside { 1.0 } else { 0.0 };
    }
    (r2s, keep)
}

#[inline(always)]
pub(super) fn rsqrt_exact(x: &[f64; LANES]) -> [f64; LANES] {
    let mut y = [0.0; LANES];
    for l in 0..LANES {
        y[l] = 1.0 / x[l].sqrt();
    }
    y
}

/// Block `rows` of the parallel (fixed-moment) pair loop, adding into `buf` (force on i: +,
/// on j: −).
#[inline(always)]
pub(super) fn parallel_block_impl<const PERIODIC: bool, const FULL: bool>(
    k: &Parallel,
    part: &Part,
    buf: &mut [Acc],
    rsqrt: impl Fn(&[f64; LANES]) -> [f64; LANES],
) {
    let [ex, ey, ez] = k.e;
    let img = images(k.period);
    let c3 = 3.0 * MU0_4PI;
    let mut js = [0usize; LANES];
    let mut w = [0.0; LANES];
    for pos in part.range.clone() {
        let (i, dst) = target::<FULL>(part, pos);
        let (xi, yi, zi) = (k.x[i], k.y[i], k.z[i]);
        let c0 = c3 * k.m[i];
        let r = part.rows.row(i);
        let mut ax = [0.0; LANES];
        let mut ay = [0.0; LANES];
        let mut az = [0.0; LANES];
        for c in 0..r.len(i, FULL).div_ceil(LANES) {
            r.chunk(i, c, FULL, &mut js, &mut w);
            let mut dx = [0.0; LANES];
            let mut dy = [0.0; LANES];
            let mut dz = [0.0; LANES];
            let mut mj = [0.0; LANES];
            for l in 0..LANES {
                dx[l] = xi - k.x[js[l]];
                dy[l] = yi - k.y[js[l]];
                dz[l] = zi - k.z[js[l]];
                mj[l] = k.m[js[l]];
            }
            let (r2s, keep) = band::<PERIODIC>([&mut dx, &mut dy, &mut dz], &w, k.rc2, k.rin2, img);
            let inv_r = rsqrt(&r2s);
            let mut fx = [0.0; LANES];
            let mut fy = [0.0; LANES];
            let mut fz = [0.0; LANES];
            for l in 0..LANES {
                let inv_r2 = inv_r[l] * inv_r[l];
                let inv_r5 = inv_r2 * inv_r2 * inv_r[l];
                let s = dx[l] * ex + dy[l] * ey + dz[l] * ez;
                let c = keep[l] * c0 * mj[l] * inv_r5;
                let radial = 1.0 - 5.0 * s * s * inv_r2;
                let two_s = 2.0 * s;
                fx[l] = c * (two_s * ex + radial * dx[l]);
                fy[l] = c * (two_s * ey + radial * dy[l]);
                fz[l] = c * (two_s * ez + radial * dz[l]);
                ax[l] += fx[l];
                ay[l] += fy[l];
                az[l] += fz[l];
            }
            if !FULL {
                for l in 0..LANES {
                    let b = &mut buf[js[l]];
                    b[0] -= fx[l];
                    b[1] -= fy[l];
                    b[2] -= fz[l];
                }
            }
        }
        let b = &mut buf[dst];
        b[0] += reduce(&ax);
        b[1] += reduce(&ay);
        b[2] += reduce(&az);
    }
}

/// Row and output entry of row `pos` of a part (see [`Part`]).
#[inline(always)]
pub(super) fn target<const FULL: bool>(part: &Part, pos: usize) -> (usize, usize) {
    (pos, if FULL { pos - part.range.start } else { pos })
}

/// The sum of 8 lanes in a fixed order (pairs 4 apart, then 2, then 1), the order the vector
/// loops reduce in.
#[inline(always)]
pub(crate) fn reduce(a: &[f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// Block `rows` of the general pair loop: forces (`field` false, N; on j: −) or dipole fields
/// (`field` true, A/m; the field at j from i uses mᵢ with the same r).
#[inline(always)]
pub(super) fn general_block_impl<const PERIODIC: bool, const FULL: bool>(
    k: &General,
    part: &Part,
    field: bool,
    buf: &mut [Acc],
    rsqrt: impl Fn(&[f64; LANES]) -> [f64; LANES],
) {
    let img = images(k.period);
    let mut js = [0usize; LANES];
    let mut w = [0.0; LANES];
    let c4 = 1.0 / (4.0 * std::f64::consts::PI);
    let c3 = 3.0 * MU0_4PI;
    for pos in part.range.clone() {
        let (i, dst) = target::<FULL>(part, pos);
        let (xi, yi, zi) = (k.x[i], k.y[i], k.z[i]);
        let (mix, miy, miz) = (k.mx[i], k.my[i], k.mz[i]);
        let r = part.rows.row(i);
        let mut ax = [0.0; LANES];
        let mut ay = [0.0; LANES];
        let mut az = [0.0; LANES];
        for c in 0..r.len(i, FULL).div_ceil(LANES) {
            r.chunk(i, c, FULL, &mut js, &mut w);
            let mut g = [[0.0; LANES]; 6];
            for l in 0..LANES {
                let j = js[l];
                g[0][l] = xi - k.x[j];
                g[1][l] = yi - k.y[j];
                g[2][l] = zi - k.z[j];
                g[3][l] = k.mx[j];
                g[4][l] = k.my[j];
                g[5][l] = k.mz[j];
            }
            let [gx, gy, gz, ..] = &mut g;
            let (r2s, keep) = band::<PERIODIC>([gx, gy, gz], &w, k.rc2, k.rin2, img);
            let inv_r = rsqrt(&r2s);
            let mut o = [[0.0; LANES]; 3];
            for l in 0..LANES {
                let (dx, dy, dz) = (g[0][l], g[1][l], g[2][l]);
                let (mjx, mjy, mjz) = (g[3][l], g[4][l], g[5][l]);
                let inv_r2 = inv_r[l] * inv_r[l];
                let mjr = mjx * dx + mjy * dy + mjz * dz;
                let mir = mix * dx + miy * dy + miz * dz;
                if field {
                    // H at i from j = (1/4π)(3 (mⱼ·r) r / r⁵ − mⱼ / r³); at j from i the same
                    // with mᵢ (r → −r leaves it unchanged).
                    let c = keep[l] * c4 * inv_r2 * inv_r[l];
                    let sj = 3.0 * mjr * inv_r2;
                    let si = 3.0 * mir * inv_r2;
                    ax[l] += c * (sj * dx - mjx);
                    ay[l] += c * (sj * dy - mjy);
                    az[l] += c * (sj * dz - mjz);
                    o[0][l] = -c * (si * dx - mix);
                    o[1][l] = -c * (si * dy - miy);
                    o[2][l] = -c * (si * dz - miz);
                } else {
                    let mij = mix * mjx + miy * mjy + miz * mjz;
                    let c = keep[l] * c3 * inv_r2 * inv_r2 * inv_r[l];
                    let radial = mij - 5.0 * mir * mjr * inv_r2;
                    let f = [
                        c * (mir * mjx + mjr * mix + radial * dx),
                        c * (mir * mjy + mjr * miy + radial * dy),
                        c * (mir * mjz + mjr * miz + radial * dz),
                    ];
                    ax[l] += f[0];
                    ay[l] += f[1];
                    az[l] += f[2];
                    o[0][l] = f[0];
                    o[1][l] = f[1];
                    o[2][l] = f[2];
                }
            }
            // Forces: subtract from j. Fields: `o` holds −H_j, so subtracting adds H_j.
            if !FULL {
                for l in 0..LANES {
                    let b = &mut buf[js[l]];
                    b[0] -= o[0][l];
                    b[1] -= o[1][l];
                    b[2] -= o[2][l];
                }
            }
        }
        let b = &mut buf[dst];
        b[0] += reduce(&ax);
        b[1] += reduce(&ay);
        b[2] += reduce(&az);
    }
}
