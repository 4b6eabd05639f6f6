use super::*;

/// One block of [`evaluate`], one candidate at a time (any box).
pub(super) fn block_scalar(
    law: &ContactLaw,
    c: &Candidates,
    delta: &impl Fn(usize, f64) -> f64,
    pairs: &[(u32, u32)],
    b: &mut Block,
) -> BlockStats {
    b.closed.fill(0);
    b.pushing.fill(0);
    b.felt.fill(0);
    let mut s = BlockStats::default();
    for (l, &(i, j)) in pairs.iter().enumerate() {
        let q = b.start + l;
        let (i, j) = (i as usize, j as usize);
        let mut d = [0.0; 3];
        let mut r2 = 0.0;
        for k in 0..3 {
            d[k] = delta(k, c.x[k][i] - c.x[k][j]);
            r2 += d[k] * d[k];
        }
        let touch = c.radius[i] + c.radius[j];
        let closed = r2 < touch * touch;
        let r = r2.sqrt();
        let g = touch - r;
        let inv_r = 1.0 / r;
        let nrm = [d[0] * inv_r, d[1] * inv_r, d[2] * inv_r];
        let vn = -((c.v[0][i] - c.v[0][j]) * nrm[0] + (c.v[1][i] - c.v[1][j]) * nrm[1] + (c.v[2][i] - c.v[2][j]) * nrm[2]);
        let (f, raw) = law.force_with(g, vn, law.xi * c.cu[q]);
        let (f, g) = if closed { (f, g) } else { (0.0, 0.0) };
        // Off the near pairs a dipole term of +0 is added, as the vector paths do.
        let fd = c.dipoles.map(|dip| {
            if (dip.near[q / 8] >> (q % 8)) & 1 == 1 && r2 > 0.0 {
                let e = dip.e;
                let inv_r2 = inv_r * inv_r;
                let inv_r5 = inv_r2 * inv_r2 * inv_r;
                let s = d[0] * e[0] + d[1] * e[1] + d[2] * e[2];
                let cd = 3.0 * MU0_4PI * dip.m[i] * dip.m[j] * inv_r5;
                let radial = 1.0 - 5.0 * s * s * inv_r2;
                let two_s = 2.0 * s;
                [0, 1, 2].map(|k| cd * (two_s * e[k] + radial * d[k]))
            } else {
                [0.0; 3]
            }
        });
        for k in 0..3 {
            b.f[k][l] = match fd {
                Some(fd) => f * nrm[k] + fd[k],
                None => f * nrm[k],
            };
        }
        b.closed[l / 8] |= (closed as u8) << (l % 8);
        b.pushing[l / 8] |= ((closed && raw > 0.0) as u8) << (l % 8);
        b.felt[l / 8] |= ((raw.abs() > c.band) as u8) << (l % 8);
        s.contacts += closed as usize;
        s.energy[l % 8] += 0.5 * law.kn * g * g;
        let ratio = g / c.radius[i].min(c.radius[j]);
        if ratio > s.max_ratio {
            (s.max_ratio, s.max_at) = (ratio, Some(q));
        }
    }
    s
}

/// The largest of the lanes' ratios into `s`; among equal ones the earliest candidate, as the
/// scalar loop keeps (a lane that never rose above 0 has candidate −1).
pub(super) fn pick_largest(r: &[f64], at: &[i64], s: &mut BlockStats) {
    for (&r, &at) in r.iter().zip(at) {
        if at >= 0 && (r > s.max_ratio || (r == s.max_ratio && s.max_at.is_some_and(|m| (at as usize) < m))) {
            (s.max_ratio, s.max_at) = (r, Some(at as usize));
        }
    }
}
