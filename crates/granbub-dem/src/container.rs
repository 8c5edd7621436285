//! The container: an axis-aligned box of plane walls (bottom, four sides, optional lid) that can
//! vibrate vertically, y_box(t) = A sin(2π f t) (paper section 2: A = 1 mm, f = 10 Hz).
//!
//! Two exact treatments of the vibration of a rigid box (docs/physics.md §3):
//! - [`VibrationFrame::Lab`]: the walls move; the wall velocity (0, ẏ_box, 0) enters every wall contact;
//! - [`VibrationFrame::Box`]: walls at rest, the box acceleration moved into gravity:
//!   g_eff(t) = g + ÿ_box(t) = g − A(2πf)² sin(2πf t), along −y.

use crate::error::DemError;
use crate::vec3::Vec3;

/// Sinusoidal vertical vibration y_box(t) = A sin(2π f t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vibration {
    /// Amplitude A \[m\].
    pub amplitude: f64,
    /// Frequency f \[Hz\].
    pub frequency: f64,
}

impl Vibration {
    /// The paper's vibration: A = 1 mm, f = 10 Hz (Γ = A(2πf)²/g = 0.40).
    pub fn paper() -> Self {
        Vibration {
            amplitude: 1e-3,
            frequency: 10.0,
        }
    }
    #[inline]
    fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.frequency
    }
    /// Displacement y_box(t) = A sin(ωt).
    #[inline]
    pub fn displacement(&self, t: f64) -> f64 {
        self.amplitude * (self.omega() * t).sin()
    }
    /// Velocity ẏ_box(t) = Aω cos(ωt).
    #[inline]
    pub fn velocity(&self, t: f64) -> f64 {
        self.amplitude * self.omega() * (self.omega() * t).cos()
    }
    /// Acceleration ÿ_box(t) = −Aω² sin(ωt).
    #[inline]
    pub fn acceleration(&self, t: f64) -> f64 {
        -self.amplitude * self.omega().powi(2) * (self.omega() * t).sin()
    }
    /// Dimensionless acceleration Γ = A(2πf)²/g.
    pub fn gamma(&self, g: f64) -> f64 {
        self.amplitude * self.omega().powi(2) / g
    }
}

/// Which frame the vibration is computed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VibrationFrame {
    /// Walls move in the lab frame.
    #[default]
    Lab,
    /// Walls at rest, g_eff(t) in the box frame.
    Box,
}

/// Wall indices: 0 x-low, 1 x-high, 2 bottom (y-low), 3 lid (y-high), 4 z-low, 5 z-high.
pub const WALL_NAMES: [&str; 6] = ["x_low", "x_high", "bottom", "lid", "z_low", "z_high"];
/// Index of the bottom wall.
pub const BOTTOM: usize = 2;

/// An axis-aligned box of plane walls.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxContainer {
    /// Lower corner at rest \[m\].
    pub lo: Vec3,
    /// Upper corner at rest \[m\] (the lid height if `lid`).
    pub hi: Vec3,
    /// Whether the top (y-high) wall exists.
    pub lid: bool,
    /// Material index of each wall (see [`WALL_NAMES`]).
    pub wall_material: [u8; 6],
    /// Vertical vibration of the whole box, if any.
    pub vibration: Option<Vibration>,
    /// The frame the vibration is applied in (moving walls, or g_eff(t) in the box frame).
    pub frame: VibrationFrame,
}

impl BoxContainer {
    /// An open-top box \[0, w\] × \[0, h\] × \[0, t\] with all walls of material `mat`.
    pub fn open_top(width: f64, height: f64, depth: f64, mat: u8) -> Self {
        BoxContainer {
            lo: [0.0; 3],
            hi: [width, height, depth],
            lid: false,
            wall_material: [mat; 6],
            vibration: None,
            frame: VibrationFrame::Lab,
        }
    }

    /// Checks the box: finite, ordered bounds wider than `max_diameter` on each axis, and a valid
    /// vibration.
    pub fn validate(&self, max_diameter: f64) -> Result<(), DemError> {
        for (k, axis) in ["x (width)", "y (height)", "z (depth)"].iter().enumerate() {
            let ext = self.hi[k] - self.lo[k];
            if !(ext.is_finite() && ext > max_diameter) {
                return Err(DemError::invalid(
                    &format!("container extent along {axis}"),
                    ext,
                    "must be finite and larger than the largest particle diameter",
                ));
            }
        }
        if let Some(v) = self.vibration {
            if !(v.amplitude.is_finite() && v.amplitude >= 0.0) {
                return Err(DemError::invalid(
                    "vibration.amplitude",
                    v.amplitude,
                    "must be >= 0 m",
                ));
            }
            if !(v.frequency.is_finite() && v.frequency >= 0.0) {
                return Err(DemError::invalid(
                    "vibration.frequency",
                    v.frequency,
                    "must be >= 0 Hz",
                ));
            }
        }
        Ok(())
    }

    /// Vertical offset of the walls at time t (lab frame only; zero in the box frame).
    #[inline]
    pub fn wall_offset(&self, t: f64) -> f64 {
        match (self.vibration, self.frame) {
            (Some(v), VibrationFrame::Lab) => v.displacement(t),
            _ => 0.0,
        }
    }

    /// Velocity of all walls at time t (lab frame only).
    #[inline]
    pub fn wall_velocity(&self, t: f64) -> Vec3 {
        match (self.vibration, self.frame) {
            (Some(v), VibrationFrame::Lab) => [0.0, v.velocity(t), 0.0],
            _ => [0.0; 3],
        }
    }

    /// Effective gravity at time t: g itself in the lab frame, g − ÿ_box(t) ŷ in the box frame.
    #[inline]
    pub fn effective_gravity(&self, g: Vec3, t: f64) -> Vec3 {
        match (self.vibration, self.frame) {
            (Some(v), VibrationFrame::Box) => [g[0], g[1] - v.acceleration(t), g[2]],
            _ => g,
        }
    }

    /// Velocity of the box in the lab frame (for converting box-frame velocities).
    pub fn box_velocity(&self, t: f64) -> f64 {
        self.vibration.map(|v| v.velocity(t)).unwrap_or(0.0)
    }

    /// Displacement of the box in the lab frame.
    pub fn box_displacement(&self, t: f64) -> f64 {
        self.vibration.map(|v| v.displacement(t)).unwrap_or(0.0)
    }
}
