//! Physical constants and unit conversions. Everything inside mrbench is SI.

/// Vacuum permeability μ0, H/m (CODATA 2018: 1.25663706212e-6).
pub const MU0: f64 = 1.256_637_062_12e-6;

/// Metres per millimetre.
pub const MM: f64 = 1e-3;

/// Pascals per bar.
pub const BAR: f64 = 1e5;

/// Cubic metres per second in one litre per minute.
pub const L_PER_MIN: f64 = 1e-3 / 60.0;
