//! Cameras: an orbit camera around a target and the presets of `aaubot render --camera`.

use aaubot_core::scene::Scene;
use glam::{Mat4, Vec3};

/// Where the camera is and what it looks at (world, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraView {
    /// Eye position [m].
    pub eye: Vec3,
    /// Point looked at [m].
    pub target: Vec3,
    /// Vertical field of view [rad].
    pub fov_y_rad: f32,
}

impl CameraView {
    /// View-projection matrix for a target of `aspect` = width / height (wgpu depth 0..1).
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let dist = (self.eye - self.target).length().max(0.1);
        let proj = Mat4::perspective_rh(self.fov_y_rad, aspect.max(1e-3), 0.02 * dist, 50.0 * dist);
        proj * Mat4::look_at_rh(self.eye, self.target, Vec3::Z)
    }
}

/// Named camera placements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraPreset {
    /// In front of the robot (on +x), looking back at it.
    Front,
    /// On the robot's right (-y), looking left.
    Side,
    /// From above, slightly tilted so the legs show.
    Top,
    /// Three-quarter view that follows the pelvis.
    Follow,
}

impl CameraPreset {
    /// Parses `front`, `side`, `top` or `follow`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "front" => Some(Self::Front),
            "side" => Some(Self::Side),
            "top" => Some(Self::Top),
            "follow" => Some(Self::Follow),
            _ => None,
        }
    }

    /// The name [`CameraPreset::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Front => "front",
            Self::Side => "side",
            Self::Top => "top",
            Self::Follow => "follow",
        }
    }
}

/// An orbit camera: azimuth and elevation around a target at a distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Angle about z from +x [rad].
    pub azimuth_rad: f32,
    /// Angle above the horizontal [rad].
    pub elevation_rad: f32,
    /// Distance from the target [m].
    pub distance_m: f32,
    /// Point looked at [m].
    pub target: Vec3,
}

impl OrbitCamera {
    /// The preset around the robot of `scene`: looking at the middle of its boxes from far
    /// enough that the whole robot (and a margin) fits the vertical field of view.
    pub fn preset(preset: CameraPreset, scene: &Scene) -> Self {
        let (mut lo, mut hi) = scene.bounds();
        let p = scene.pelvis_m;
        if !(lo.is_finite() && hi.is_finite()) {
            // No links (an empty scene): frame a robot-sized region around the pelvis.
            lo = p - aaubot_core::DVec3::new(0.3, 0.3, 0.9);
            hi = p + aaubot_core::DVec3::new(0.3, 0.3, 0.9);
        }
        let (bottom, top) = (scene.ground_z_m.min(lo.z), hi.z.max(p.z + 0.5));
        let target = Vec3::new(p.x as f32, p.y as f32, (0.5 * (bottom + top)) as f32);
        let height = (top - bottom).max((hi - lo).truncate().length()) as f32;
        let fov = 0.7f32;
        let distance_m = (0.5 * 1.4 * height / (0.5 * fov).tan()).max(1.0);
        let (azimuth_rad, elevation_rad) = match preset {
            CameraPreset::Front => (0.0, 0.12),
            CameraPreset::Side => (-std::f32::consts::FRAC_PI_2, 0.12),
            CameraPreset::Top => (-0.6, 1.25),
            CameraPreset::Follow => (-0.75, 0.35),
        };
        Self {
            azimuth_rad,
            elevation_rad,
            distance_m,
            target,
        }
    }

    /// The camera's eye and target.
    pub fn view(&self) -> CameraView {
        let (sa, ca) = self.azimuth_rad.sin_cos();
        let (se, ce) = self.elevation_rad.clamp(-1.5, 1.5).sin_cos();
        let eye = self.target + Vec3::new(ca * ce, sa * ce, se) * self.distance_m;
        CameraView {
            eye,
            target: self.target,
            fov_y_rad: 0.7,
        }
    }
}
