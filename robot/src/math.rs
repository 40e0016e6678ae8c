//! Type aliases for the math used throughout copre: f64, nalgebra, SI units.

/// A 3-vector (metres, newtons, radians per second, ... as the name it is bound to says).
pub type Vector3 = nalgebra::Vector3<f64>;
/// A 6-vector; spatial quantities are ordered `[linear; angular]`.
pub type Vector6 = nalgebra::Vector6<f64>;
/// A 3×3 matrix (rotations, inertia tensors).
pub type Matrix3 = nalgebra::Matrix3<f64>;
/// A dynamically sized vector, one entry per joint.
pub type DVector = nalgebra::DVector<f64>;
/// A dynamically sized matrix.
pub type DMatrix = nalgebra::DMatrix<f64>;
/// A 3×d matrix: the translational Jacobian.
pub type Matrix3xX = nalgebra::Matrix3xX<f64>;
/// A 6×d matrix: the geometric Jacobian, rows `[linear; angular]`.
pub type Matrix6xX = nalgebra::Matrix6xX<f64>;
/// A rigid transform. Named `a_from_b`: it maps coordinates in frame `b` to frame `a`.
pub type Isometry3 = nalgebra::Isometry3<f64>;
/// A unit quaternion rotation.
pub type UnitQuaternion = nalgebra::UnitQuaternion<f64>;
/// A unit-length 3-vector (joint axes).
pub type UnitVector3 = nalgebra::Unit<Vector3>;

/// Standard gravity used by the ARX SDK (`gravity_vector (0, 0, -9.807)`), m/s².
pub const STANDARD_GRAVITY_M_S2: f64 = 9.807;

/// Gravity pointing along world −z with [`STANDARD_GRAVITY_M_S2`], m/s².
pub fn default_gravity() -> Vector3 {
    Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_M_S2)
}
