//! The robot's sensors (Section 3.2) read from the plant: motor encoders (2048 quadcounts per
//! motor turn, on the motor side of the gear), potentiometers (10 bit over 270 deg, noisy), the
//! force-torque sensors (wrench at each ankle and the raw strain signals it implies through the
//! inverse of calibration matrix A.5/A.6 plus a zero offset), and the IMU on the torso (Euler
//! angles, rate of turn, specific force). Noise and offsets come from a seeded generator, so a
//! run is reproducible bit for bit.

use super::{CORNERS, PER_FOOT, Plant, PlantOutputs, PlantState};
use crate::kinematics::{KinematicsData, Root, Wrench, forward_kinematics};
use crate::math::{Mat6, Vec6, invert};
use crate::model::{BELOW_FTS, LINK_TORSO, NUM_JOINTS};
pub use crate::readings::SensorReadings;
use glam::{DMat3, DVec3};

/// Noise settings (not in the thesis; `docs/model.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSettings {
    /// Seed of the noise generator.
    pub seed: u64,
    /// Standard deviation of each FTS channel's zero offset [um/m].
    pub fts_zero_offset_um_m: f64,
    /// FTS channel noise, one standard deviation [um/m].
    pub fts_noise_um_m: f64,
    /// IMU angle noise, one standard deviation [deg].
    pub imu_angle_noise_deg: f64,
}

impl Default for SensorSettings {
    fn default() -> Self {
        Self {
            seed: 1,
            fts_zero_offset_um_m: 20.0,
            fts_noise_um_m: 2.0,
            imu_angle_noise_deg: 0.05,
        }
    }
}

/// Sensor models with their noise state.
#[derive(Clone, Debug)]
pub struct Sensors {
    settings: SensorSettings,
    rng: u64,
    to_strain: [Mat6; 2],
    zero: [Vec6; 2],
    previous: Option<(f64, DMat3, DVec3, DVec3)>,
}

impl Sensors {
    /// Sensors for `plant`'s model; the FTS zero offsets are drawn now.
    pub fn new(plant: &Plant, settings: SensorSettings) -> Self {
        let p = plant.model().params();
        let inv = |c: &Mat6| invert(c).unwrap_or([[0.0; 6]; 6]);
        let mut s = Self {
            settings,
            rng: settings.seed.max(1),
            to_strain: [inv(&p.fts.calibration_right), inv(&p.fts.calibration_left)],
            zero: [[0.0; 6]; 2],
            previous: None,
        };
        for f in 0..2 {
            for k in 0..6 {
                s.zero[f][k] = settings.fts_zero_offset_um_m * s.gauss();
            }
        }
        s
    }

    /// The FTS zero points (what a start-up measurement with no load would give).
    pub fn fts_zero(&self) -> [Vec6; 2] {
        self.zero
    }

    fn uniform(&mut self) -> f64 {
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        (self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn gauss(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        libm::sqrt(-2.0 * libm::log(u)) * libm::cos(core::f64::consts::TAU * v)
    }

    /// Reads every sensor in state `s` with the contact forces of the last step `out`.
    pub fn read(&mut self, plant: &Plant, s: &PlantState, out: &PlantOutputs) -> SensorReadings {
        let model = plant.model();
        let p = model.params();
        let qc_per_rad = f64::from(p.sensors.encoder_quadcounts_per_rev) / core::f64::consts::TAU;
        let mut r = SensorReadings {
            time_s: s.time_s,
            encoder_qc: [0; NUM_JOINTS],
            motor_rpm: [0; NUM_JOINTS],
            potentiometer: [0; NUM_JOINTS],
            fts_wrench: [Wrench::default(); 2],
            fts_strain: [[0.0; 6]; 2],
            imu_euler_deg: [0.0; 3],
            imu_rate: DVec3::ZERO,
            imu_specific_force: DVec3::ZERO,
        };
        // Encoders and potentiometers.
        let counts = f64::from(1u32 << p.sensors.potentiometer_bits);
        for j in 0..NUM_JOINTS {
            if let Some(g) = model.drive(j).map(|d| d.total_gear_ratio) {
                let motor = g * s.q[j] + s.gear_torsion[j];
                r.encoder_qc[j] = sat_i32(libm::floor(motor * qc_per_rad));
                r.motor_rpm[j] =
                    sat_i32(libm::round(s.motor_rate[j] * 60.0 / core::f64::consts::TAU));
            }
            let noisy = s.q[j] + p.sensors.potentiometer_noise_rad * self.gauss();
            let c = libm::round(counts / 2.0 + noisy / p.sensors.potentiometer_span_rad * counts);
            r.potentiometer[j] = c.clamp(0.0, counts - 1.0) as u16;
        }
        // Force-torque sensors: the ground's forces on the foot (and toe) plus the weight of
        // the parts below the sensor, about the sensor centre, in the foot frame.
        let mut kin = KinematicsData::default();
        forward_kinematics(model, model.tree(Root::Pelvis), &s.base, &s.q, &mut kin);
        let g = model.gravity();
        for (f, (below, ankle)) in BELOW_FTS.into_iter().zip([1usize, 12]).enumerate() {
            let rf = kin.link_rotation[below[0]];
            let centre =
                kin.joint_origin[ankle] - rf * DVec3::new(0.0, 0.0, p.fts.centre_below_ankle_m);
            let mut force = DVec3::ZERO;
            let mut moment = DVec3::ZERO;
            for c in f * PER_FOOT..(f + 1) * PER_FOOT {
                let (link, zp) = plant.corners[c];
                let point = kin.point_on_link(model, link, zp);
                let fc = out.corner_force_n[c];
                force += fc;
                moment += (point - centre).cross(fc);
            }
            for link in below {
                let w = DVec3::new(0.0, 0.0, -model.link_mass_kg[link] * g);
                force += w;
                moment += (kin.link_com[link] - centre).cross(w);
            }
            // The sensor measures what the foot exerts on the leg above it.
            let wrench = Wrench {
                force_n: rf.transpose() * force,
                moment_nm: rf.transpose() * moment,
            };
            r.fts_wrench[f] = wrench;
            let fv = [
                wrench.force_n.x,
                wrench.force_n.y,
                wrench.force_n.z,
                wrench.moment_nm.x,
                wrench.moment_nm.y,
                wrench.moment_nm.z,
            ];
            for k in 0..6 {
                let v: f64 = (0..6).map(|c| self.to_strain[f][k][c] * fv[c]).sum();
                r.fts_strain[f][k] =
                    v + self.zero[f][k] + self.settings.fts_noise_um_m * self.gauss();
            }
        }
        // IMU on the torso: orientation, and rates and accelerations by differences.
        let rt = kin.link_rotation[LINK_TORSO];
        let pos = kin.link_anchor[LINK_TORSO];
        let (roll, pitch, yaw) = euler_zyx(&rt);
        let noise = self.settings.imu_angle_noise_deg;
        r.imu_euler_deg = [
            roll.to_degrees() + noise * self.gauss(),
            pitch.to_degrees() + noise * self.gauss(),
            yaw.to_degrees() + noise * self.gauss(),
        ];
        let (rate, velocity, accel) = match self.previous {
            Some((t, r_prev, p_prev, v_prev)) if s.time_s > t => {
                let dt = s.time_s - t;
                let d = r_prev.transpose() * rt;
                let w = DVec3::new(
                    d.y_axis.z - d.z_axis.y,
                    d.z_axis.x - d.x_axis.z,
                    d.x_axis.y - d.y_axis.x,
                ) * (0.5 / dt);
                let v = (pos - p_prev) / dt;
                (w, v, (v - v_prev) / dt)
            }
            _ => (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO),
        };
        self.previous = Some((s.time_s, rt, pos, velocity));
        r.imu_rate = rate;
        r.imu_specific_force = rt.transpose() * (accel + DVec3::new(0.0, 0.0, g));
        let _ = CORNERS;
        r
    }
}

fn sat_i32(v: f64) -> i32 {
    if v.is_nan() {
        0
    } else {
        v.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
}

/// Z-Y-X Euler angles (roll, pitch, yaw) of a rotation, as the Xsens reports them.
pub fn euler_zyx(r: &DMat3) -> (f64, f64, f64) {
    let (r31, r32, r33, r21, r11) = (r.x_axis.z, r.y_axis.z, r.z_axis.z, r.x_axis.y, r.x_axis.x);
    (
        libm::atan2(r32, r33),
        libm::atan2(-r31, libm::sqrt(r32 * r32 + r33 * r33)),
        libm::atan2(r21, r11),
    )
}
