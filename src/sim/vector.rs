//! The one abstraction over dimension: a small vector trait implemented for glam's `Vec2` and
//! `Vec3`. Every numerical routine is written once against it; the scene picks the dimension at
//! run time and monomorphisation gives true 2D code (2-vectors, 3² neighbour cells) and 3D code.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use glam::{Vec2, Vec3};

/// A position, velocity or acceleration in 2 or 3 dimensions, in `f32`.
pub trait Vector:
    Copy
    + Send
    + Sync
    + Default
    + PartialEq
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f32, Output = Self>
    + Div<f32, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f32>
    + Neg<Output = Self>
    + 'static
{
    /// Number of components: 2 or 3.
    const DIM: usize;
    const ZERO: Self;

    fn dot(self, rhs: Self) -> f32;
    fn length_squared(self) -> f32 {
        self.dot(self)
    }
    fn length(self) -> f32 {
        self.length_squared().sqrt()
    }
    fn axis(self, axis: usize) -> f32;
    fn set_axis(&mut self, axis: usize, value: f32);
    fn min_by_axis(self, rhs: Self) -> Self;
    fn max_by_axis(self, rhs: Self) -> Self;
    fn is_finite(self) -> bool;
    /// Every component equal to `x`.
    fn splat_xyz(x: f32) -> Self {
        Self::from_xyz([x; 3])
    }
    /// Takes the first `DIM` components; the scene stores every vector with z = 0 in 2D.
    fn from_xyz(xyz: [f32; 3]) -> Self;
    /// The vector whose components are `component(d)` for the axes `d < DIM` (component
    /// arrays read one particle at a time).
    #[inline(always)]
    fn from_fn(component: impl Fn(usize) -> f32) -> Self {
        Self::from_xyz(std::array::from_fn(|d| if d < Self::DIM { component(d) } else { 0.0 }))
    }
    /// Pads with z = 0 in 2D, so the renderer and the dumps see one shape.
    fn to_xyz(self) -> [f32; 3];
}

impl Vector for Vec2 {
    const DIM: usize = 2;
    const ZERO: Self = Vec2::ZERO;

    #[inline(always)]
    fn dot(self, rhs: Self) -> f32 {
        self.x * rhs.x + self.y * rhs.y
    }
    #[inline(always)]
    fn axis(self, axis: usize) -> f32 {
        self[axis]
    }
    #[inline(always)]
    fn set_axis(&mut self, axis: usize, value: f32) {
        self[axis] = value;
    }
    #[inline(always)]
    fn min_by_axis(self, rhs: Self) -> Self {
        self.min(rhs)
    }
    #[inline(always)]
    fn max_by_axis(self, rhs: Self) -> Self {
        self.max(rhs)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        Vec2::is_finite(self)
    }
    fn from_xyz(xyz: [f32; 3]) -> Self {
        Vec2::new(xyz[0], xyz[1])
    }
    fn to_xyz(self) -> [f32; 3] {
        [self.x, self.y, 0.0]
    }
}

impl Vector for Vec3 {
    const DIM: usize = 3;
    const ZERO: Self = Vec3::ZERO;

    #[inline(always)]
    fn dot(self, rhs: Self) -> f32 {
        self.x * rhs.x + self.y * rhs.y + self.z * rhs.z
    }
    #[inline(always)]
    fn axis(self, axis: usize) -> f32 {
        self[axis]
    }
    #[inline(always)]
    fn set_axis(&mut self, axis: usize, value: f32) {
        self[axis] = value;
    }
    #[inline(always)]
    fn min_by_axis(self, rhs: Self) -> Self {
        self.min(rhs)
    }
    #[inline(always)]
    fn max_by_axis(self, rhs: Self) -> Self {
        self.max(rhs)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        Vec3::is_finite(self)
    }
    fn from_xyz(xyz: [f32; 3]) -> Self {
        Vec3::from_array(xyz)
    }
    fn to_xyz(self) -> [f32; 3] {
        self.to_array()
    }
}
