/// Four f64 on a 32-byte boundary: the element of [`Rows4`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub(super) struct Aligned4([f64; 4]);

/// A growable array of [f64; 4] rows that starts on a 32-byte boundary, for the rows the
/// vector loops load and store 32 bytes at a time: the [x, y, z, m] rows ([`Parallel::xyzm`](super::Parallel::xyzm))
/// and the loops' accumulators ([`BlockBufs`](super::BlockBufs)). A `Vec<[f64; 4]>` is only 8-byte aligned:
/// placed 16 bytes off a 32-byte boundary (as the allocator often places it), every other row
/// straddles two cache lines. On the paper's 1000 spheres at a 4-diameter cutoff, aligned rows
/// and accumulators give Verlet steps of about 64–65 µs against 67–68 µs with both 16 bytes
/// off, 2 cores.
#[derive(Clone, Debug, Default)]
pub struct Rows4(Vec<Aligned4>);

impl Rows4 {
    /// Resize to `n` rows, new ones set to `value`.
    pub fn resize(&mut self, n: usize, value: [f64; 4]) {
        self.0.resize(n, Aligned4(value));
    }
    pub fn clear(&mut self) {
        self.0.clear();
    }
    /// The rows replaced by those of `rows`.
    pub fn fill_from(&mut self, rows: impl IntoIterator<Item = [f64; 4]>) {
        self.0.clear();
        self.0.extend(rows.into_iter().map(Aligned4));
    }
}

impl std::ops::Deref for Rows4 {
    type Target = [[f64; 4]];
    fn deref(&self) -> &[[f64; 4]] {
        // SAFETY: Aligned4 is repr(C) around one [f64; 4] (size 32, no padding: align 32
        // divides 32), so n of them are n [f64; 4] in a row, aligned more than [f64; 4] needs.
        unsafe { std::slice::from_raw_parts(self.0.as_ptr().cast::<[f64; 4]>(), self.0.len()) }
    }
}

impl std::ops::DerefMut for Rows4 {
    fn deref_mut(&mut self) -> &mut [[f64; 4]] {
        // SAFETY: as in `deref`; the borrow is unique as `self`'s.
        unsafe { std::slice::from_raw_parts_mut(self.0.as_mut_ptr().cast::<[f64; 4]>(), self.0.len()) }
    }
}
