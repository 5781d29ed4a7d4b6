//! Writing several arrays from parallel tasks that each own a disjoint index range: what
//! `par_chunks_mut` does for one array, for the structure-of-arrays state (up to nine arrays per
//! pass). Each task takes the subslices of its own range, so no element is ever shared.

use std::marker::PhantomData;
use std::ops::Range;

use rayon::prelude::*;

/// A mutable slice that parallel tasks may split into disjoint ranges.
#[derive(Debug)]
pub struct Disjoint<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

impl<T> Clone for Disjoint<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Disjoint<'_, T> {}

// SAFETY: a Disjoint is a `&mut [T]` that callers split by index range; sending it to other
// threads is sound under `range`'s contract, as for `&mut [T]` with `T: Send`.
unsafe impl<T: Send> Send for Disjoint<'_, T> {}
unsafe impl<T: Send> Sync for Disjoint<'_, T> {}

impl<'a, T> Disjoint<'a, T> {
    pub fn new(slice: &'a mut [T]) -> Self {
        Self { ptr: slice.as_mut_ptr(), len: slice.len(), _borrow: PhantomData }
    }

    /// An empty stand-in (the missing third component in 2D).
    pub fn empty() -> Self {
        Self { ptr: std::ptr::NonNull::dangling().as_ptr(), len: 0, _borrow: PhantomData }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    /// The elements `range` of the slice.
    ///
    /// # Safety
    /// No other live reference may overlap `range` (each task takes only its own range).
    #[inline]
    pub unsafe fn range(self, range: Range<usize>) -> &'a mut [T] {
        assert!(range.start <= range.end && range.end <= self.len, "range out of bounds");
        // SAFETY: in bounds (checked above) and unaliased (the caller's contract).
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.end - range.start) }
    }
}

impl<T> Disjoint<'_, T> {
    /// Writes element `i`.
    ///
    /// # Safety
    /// No other task may access element `i` at the same time.
    #[inline]
    pub unsafe fn write(self, i: usize, value: T) {
        assert!(i < self.len, "index out of bounds");
        // SAFETY: in bounds (checked above) and unaliased (the caller's contract).
        unsafe { self.ptr.add(i).write(value) }
    }
}

/// The three components (or two, in 2D) of a structure-of-arrays vector field.
pub fn components<T>(arrays: &mut [Vec<T>; 3], dim: usize) -> [Disjoint<'_, T>; 3] {
    let [a, b, c] = arrays;
    [Disjoint::new(a), Disjoint::new(b), if dim == 3 { Disjoint::new(c) } else { Disjoint::empty() }]
}

/// Fills the first `dim` components of the vector field `out` over `0..n` in parallel chunks
/// of `chunk`: `fill(range, slices)` writes each chunk's own subslices. Returns the largest
/// squared norm written (f32::max ignores NaN: a non-finite value shows in the integrator).
pub fn fill_chunks(
    out: [Disjoint<'_, f32>; 3],
    n: usize,
    dim: usize,
    chunk: usize,
    fill: impl Fn(Range<usize>, &mut [&mut [f32]; 3]) + Sync,
) -> f32 {
    (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let range = c * chunk..((c + 1) * chunk).min(n);
            // SAFETY: every task takes its own chunk of indices, so the ranges are disjoint.
            let mut slices: [&mut [f32]; 3] =
                std::array::from_fn(|d| if d < dim { unsafe { out[d].range(range.clone()) } } else { &mut [] });
            fill(range.clone(), &mut slices);
            largest_squared_norm(&slices[..dim], range.len())
        })
        .reduce(|| 0.0, f32::max)
}

/// The largest Σ_d s[d][o]² over `o < len`, NaN ignored, as sixteen running maxima (one per
/// lane) so that the loop vectorises: `f32::max` folded in order did not, and took 6 % of a
/// 2D step. The maximum of finite values is the same in any order.
fn largest_squared_norm(s: &[&mut [f32]], len: usize) -> f32 {
    const W: usize = 16;
    let mut lanes = [0.0f32; W];
    let mut o = 0;
    while o + W <= len {
        let mut a2 = [0.0f32; W];
        for c in s {
            for (a, &x) in a2.iter_mut().zip(&c[o..o + W]) {
                *a += x * x;
            }
        }
        for (m, &a) in lanes.iter_mut().zip(&a2) {
            *m = if a > *m { a } else { *m };
        }
        o += W;
    }
    let mut max = lanes.iter().fold(0.0f32, |m, &a| if a > m { a } else { m });
    for o in o..len {
        let a2 = s.iter().fold(0.0f32, |a, c| a + c[o] * c[o]);
        max = if a2 > max { a2 } else { max };
    }
    max
}
