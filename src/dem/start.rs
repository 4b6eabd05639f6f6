//! A start configuration read from a file is input, checked as input: the file's box the
//! scene's, every centre inside it, no sphere through a wall and no two spheres inside each other by more than the
//! stability guard allows (`guard.max_overlap_r`, a fraction of the smaller radius). Such a
//! start would trip the guard at step 1 and read as an unstable integrator; it is refused
//! before the run instead (exit 2), naming the spheres by their ids in the file (index + 1)
//! and their positions. Random insertion places spheres that pass by construction.

use crate::dem::model::particles::{Faces, Particles, SimBox, Vec3};
use crate::limits::num;
use std::collections::HashMap;

/// The data file's box (`lo`, `hi`) is the scene's, to 4 ulps of each side: a run uses the
/// scene's box, and positions made for another box would be read into it without a word.
pub fn same_box(lo: Vec3, hi: Vec3, sbox: &SimBox) -> Result<(), String> {
    let axis = ["x", "y", "z"];
    for k in 0..3 {
        let tol = 4.0 * f64::EPSILON * sbox.length(k);
        if (lo[k] - sbox.lo[k]).abs() > tol || (hi[k] - sbox.hi[k]).abs() > tol {
            return Err(format!(
                "its box, {} from {} to {} m, is not the scene's (box.origin_m and box.size_m: {} from {} to {} m); \
                 a run takes the scene's box, so write the file for it or give the scene the file's",
                axis[k],
                num(lo[k]),
                num(hi[k]),
                axis[k],
                num(sbox.lo[k]),
                num(sbox.hi[k])
            ));
        }
    }
    Ok(())
}

/// The first sphere outside the box or through a wall, else the pair that overlaps most
/// beyond `max_overlap` (a fraction of the smaller radius) and how many pairs do: the message
/// names ids (index + 1) and positions; `Ok` when the start is sound.
pub fn check(p: &Particles, sbox: &SimBox, max_overlap: f64) -> Result<(), String> {
    let n = p.len();
    let at = |i: usize| -> Vec3 { [p.x[0][i], p.x[1][i], p.x[2][i]] };
    let place = |i: usize| {
        let x = at(i);
        format!("({}, {}, {}) m", num(x[0]), num(x[1]), num(x[2]))
    };
    let axis = ["x", "y", "z"];
    for i in 0..n {
        let r = p.radius[i];
        for k in 0..3 {
            let x = p.x[k][i];
            if !(x >= sbox.lo[k] && x <= sbox.hi[k]) {
                return Err(format!(
                    "atom {} at {} has its centre outside the scene's box, {} from {} to {} m",
                    i + 1,
                    place(i),
                    axis[k],
                    num(sbox.lo[k]),
                    num(sbox.hi[k])
                ));
            }
            if sbox.faces[k] == Faces::Walls {
                let gap = (x - sbox.lo[k]).min(sbox.hi[k] - x);
                if r - gap > max_overlap * r {
                    let wall = if x - sbox.lo[k] < sbox.hi[k] - x { sbox.lo[k] } else { sbox.hi[k] };
                    return Err(format!(
                        "atom {} at {} (radius {} m) reaches {:.3} R through the wall {} = {} m, beyond the {max_overlap} R \
                         that guard.max_overlap_r allows",
                        i + 1,
                        place(i),
                        num(r),
                        (r - gap) / r,
                        axis[k],
                        num(wall)
                    ));
                }
            }
        }
    }
    // pairs, through a grid of cells as wide as the largest sphere's diameter
    let side = 2.0 * p.radius.iter().fold(0.0f64, |a, &r| a.max(r));
    if n < 2 || !(side > 0.0) {
        return Ok(());
    }
    let cells: [i64; 3] = std::array::from_fn(|k| ((sbox.length(k) / side).floor() as i64).max(1));
    let cell_of = |i: usize| -> [i64; 3] {
        std::array::from_fn(|k| (((p.x[k][i] - sbox.lo[k]) / side).floor() as i64).clamp(0, cells[k] - 1))
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for i in 0..n {
        grid.entry(cell_of(i)).or_default().push(i);
    }
    let mut worst: Option<(f64, usize, usize, f64)> = None;
    let mut too_close = 0usize;
    for i in 0..n {
        let c = cell_of(i);
        let mut near: Vec<[i64; 3]> = Vec::with_capacity(27);
        for off in 0..27i64 {
            let d = [off % 3 - 1, off / 3 % 3 - 1, off / 9 - 1];
            let q: [i64; 3] = std::array::from_fn(|k| match sbox.faces[k] {
                Faces::Periodic => (c[k] + d[k]).rem_euclid(cells[k]),
                Faces::Walls => c[k] + d[k],
            });
            if !near.contains(&q) {
                near.push(q);
            }
        }
        for q in &near {
            for &j in grid.get(q).map_or(&[][..], |v| v.as_slice()) {
                if j <= i {
                    continue;
                }
                let d: Vec3 = std::array::from_fn(|k| sbox.wrap_delta(k, p.x[k][j] - p.x[k][i]));
                let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let overlap = (p.radius[i] + p.radius[j] - dist) / p.radius[i].min(p.radius[j]);
                if overlap > max_overlap {
                    too_close += 1;
                    if worst.is_none_or(|w| overlap > w.0) {
                        worst = Some((overlap, i, j, dist));
                    }
                }
            }
        }
    }
    match worst {
        None => Ok(()),
        Some((overlap, i, j, dist)) => {
            let others = match too_close {
                1 => String::new(),
                2 => "; 1 more pair overlaps beyond it".to_string(),
                k => format!("; {} more pairs overlap beyond it", k - 1),
            };
            let how = if dist == 0.0 { "share their centre".to_string() } else { format!("are {dist:.3e} m apart") };
            Err(format!(
                "atoms {} at {} and {} at {} {how}: they overlap by {overlap:.3} R of the smaller, beyond the {max_overlap} R \
                 that guard.max_overlap_r allows{others}",
                i + 1,
                place(i),
                j + 1,
                place(j)
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walled(l: f64) -> SimBox {
        SimBox { lo: [0.0; 3], hi: [l; 3], faces: [Faces::Walls; 3] }
    }

    #[test]
    fn a_sound_start_passes_and_each_defect_names_its_atoms() {
        let r = 1.0;
        let ok = Particles::new(&[[2.0, 2.0, 2.0], [4.05, 2.0, 2.0], [2.0, 6.0, 2.0]], &[r; 3], 1.0);
        assert_eq!(check(&ok, &walled(10.0), 0.1), Ok(()));
        let cases: [(&[Vec3], &str); 5] = [
            (&[[2.0, 2.0, 2.0], [2.0, 2.0, 2.0]], "atoms 1 at (2, 2, 2) m and 2 at (2, 2, 2) m share their centre"),
            (&[[2.0, 2.0, 2.0], [3.5, 2.0, 2.0]], "atoms 1 at (2, 2, 2) m and 2 at (3.5, 2, 2) m are 1.500e0 m apart"),
            (
                &[[2.0, 2.0, 2.0], [2.0, 11.0, 2.0]],
                "atom 2 at (2, 11, 2) m has its centre outside the scene's box, y from 0 to 10 m",
            ),
            (
                &[[2.0, 2.0, 0.5], [5.0, 5.0, 5.0]],
                "atom 1 at (2, 2, 0.5) m (radius 1 m) reaches 0.500 R through the wall z = 0 m",
            ),
            (
                &[[5.0, 5.0, 5.0], [9.5, 5.0, 5.0]],
                "atom 2 at (9.5, 5, 5) m (radius 1 m) reaches 0.500 R through the wall x = 10 m",
            ),
        ];
        for (pos, want) in cases {
            let p = Particles::new(pos, &vec![r; pos.len()], 1.0);
            let e = check(&p, &walled(10.0), 0.1).unwrap_err();
            assert!(e.starts_with(want), "{e}\n  expected: {want}");
        }
    }

    #[test]
    fn a_data_files_box_must_be_the_scenes() {
        let b = walled(10.0);
        assert_eq!(same_box([0.0; 3], [10.0; 3], &b), Ok(()));
        assert_eq!(same_box([0.0; 3], [10.0 + 8.0 * f64::EPSILON, 10.0, 10.0], &b), Ok(()));
        let e = same_box([0.0; 3], [10.0, 12.0, 10.0], &b).unwrap_err();
        assert!(
            e.starts_with("its box, y from 0 to 12 m, is not the scene's (box.origin_m and box.size_m: y from 0 to 10 m)"),
            "{e}"
        );
        assert!(same_box([-1.0, 0.0, 0.0], [10.0; 3], &b).unwrap_err().starts_with("its box, x from -1 to 10 m"));
    }

    #[test]
    fn periodic_images_are_pairs_and_the_worst_pair_is_named_with_the_count() {
        let sbox = SimBox { lo: [0.0; 3], hi: [10.0; 3], faces: [Faces::Periodic; 3] };
        let p = Particles::new(&[[0.2, 5.0, 5.0], [9.9, 5.0, 5.0], [5.0, 5.0, 5.0], [5.5, 5.0, 5.0]], &[1.0; 4], 1.0);
        let e = check(&p, &sbox, 0.1).unwrap_err();
        assert!(e.starts_with("atoms 1 at (0.2, 5, 5) m and 2 at (9.9, 5, 5) m are 3.000e-1 m apart"), "{e}");
        assert!(e.ends_with("; 1 more pair overlaps beyond it"), "{e}");
    }
}
