//! The balance point the controller can see (Section 6.2): the measured centre of pressure from
//! the force-torque sensors (Eq. 2.3, 3.4-3.5), or the model GCoM (Eq. 2.2) from the estimated
//! angles, with the stance foot at its planned place.
//!
//! Which of them a phase uses is [`super::phase::zmp_source`]; this module computes them, with
//! every input passed in: the sensors' wrenches, the estimated angles and the planned feet.

use crate::dynamics::control_model::{ACTUATED_COUNT, Actuated, to_joints};
use crate::fts::wrench_from_strain;
use crate::kinematics::{
    KinematicsData, Root, Wrench, center_of_mass, cop_from_wrench, forward_kinematics,
};
use crate::math::{Pose, Vec6};
use crate::model::{BELOW_FTS, RobotModel, TOE_JOINTS};
use crate::readings::SensorReadings;
use crate::trajectory::SupportPhase;
use glam::{DMat3, DVec2, DVec3};

/// The ZMP estimator: the nominal model, the FTS zero points taken at start-up, and a
/// kinematics buffer.
#[derive(Clone, Debug)]
pub struct ZmpEstimator {
    model: RobotModel,
    fts_zero: [Vec6; 2],
    left_fts_defective: bool,
    foot_weight: bool,
    kin: KinematicsData,
    /// Each sensor's centre from its toe joint in the foot frame [m]: constant, the foot and
    /// the sensor being one rigid link.
    centre_from_toe: [DVec3; 2],
}

/// The ankle roll joint each sensor sits under (right, left), 0-based.
const SENSOR_ANKLES: [usize; 2] = [1, 12];

/// Where the planned feet stand: the toe joints (right, left) and the left sole's outline (for
/// the left foot's share when its sensor is defective).
#[derive(Clone, Copy, Debug)]
pub struct PlannedFeet<'a> {
    /// Right toe joint in the world [m].
    pub right_toe: DVec3,
    /// Left toe joint in the world [m].
    pub left_toe: DVec3,
    /// The left sole's outline on the ground [m].
    pub left_outline: &'a [DVec2],
}

impl ZmpEstimator {
    /// An estimator on the nominal `model` with the sensors' start-up zero points `fts_zero`
    /// (Section A.2); `left_fts_defective` drops the left sensor (Section 9.1).
    pub fn new(model: &RobotModel, fts_zero: [Vec6; 2], left_fts_defective: bool) -> Self {
        let mut z = Self {
            model: model.clone(),
            fts_zero,
            left_fts_defective,
            foot_weight: false,
            kin: KinematicsData::default(),
            centre_from_toe: [DVec3::ZERO; 2],
        };
        let feet = PlannedFeet {
            right_toe: DVec3::ZERO,
            left_toe: DVec3::ZERO,
            left_outline: &[],
        };
        z.place(&[0.0; ACTUATED_COUNT], &feet, 1.0);
        z.centre_from_toe = core::array::from_fn(|f| {
            let (rot, centre) = z.sensor_frame(f);
            rot.transpose() * (centre - z.kin.joint_origin[TOE_JOINTS[f]])
        });
        z
    }

    /// Sensor `f`'s frame (its foot's rotation) and centre in the world, from the kinematics
    /// last placed.
    fn sensor_frame(&self, f: usize) -> (DMat3, DVec3) {
        let rot = self.kin.link_rotation[BELOW_FTS[f][0]];
        let centre = self.kin.joint_origin[SENSOR_ANKLES[f]]
            - rot * DVec3::new(0.0, 0.0, self.model.params().fts.centre_below_ankle_m);
        (rot, centre)
    }

    /// Sensor `f`'s wrench `w` as the CoP is formed from it: the ground's part when the
    /// foot's weight is compensated, by the kinematics last placed.
    fn cop_wrench(&self, f: usize, w: &Wrench, rot: DMat3, centre: DVec3) -> Wrench {
        if self.foot_weight {
            self.ground_part(w, rot, centre, BELOW_FTS[f])
        } else {
            *w
        }
    }

    /// With `on`, the weight of the parts below each sensor (the foot and its toe) is taken out
    /// of its wrench before the CoP is formed, so the CoP and the force split are the ground's
    /// (`control/phase/foot_weight_compensation`). The sensor measures what the foot exerts on
    /// the leg: the ground's force plus the foot's weight, which pulls the other way, and with
    /// the left sensor defective the left foot's inferred share m g - F_z,r would also carry
    /// the right foot's 24 N (standing on Table 7.3's first posture: 76 N inferred against
    /// 51 N on the ground, which moves the balance point 9 mm towards the left foot).
    pub fn with_foot_weight(mut self, on: bool) -> Self {
        self.foot_weight = on;
        self
    }

    /// The weight of the parts below the right and the left sensor [N] (the model's masses).
    pub fn weight_below_sensors_n(&self) -> [f64; 2] {
        BELOW_FTS.map(|links| {
            links
                .iter()
                .map(|&l| self.model.link_mass_kg[l])
                .sum::<f64>()
                * self.model.gravity()
        })
    }

    /// The ground's part of a sensor's wrench `w` (sensor frame `rot`, centre `centre`): `w`
    /// less the weight of `links` about the centre, by the model's masses and the current
    /// kinematics (the stance foot is at rest: its weight is its only inertial load).
    fn ground_part(&self, w: &Wrench, rot: DMat3, centre: DVec3, links: [usize; 2]) -> Wrench {
        let g = self.model.gravity();
        let (mut force, mut moment) = (DVec3::ZERO, DVec3::ZERO);
        for link in links {
            let weight = DVec3::new(0.0, 0.0, -self.model.link_mass_kg[link] * g);
            force += weight;
            moment += (self.kin.link_com[link] - centre).cross(weight);
        }
        Wrench {
            force_n: w.force_n - rot.transpose() * force,
            moment_nm: w.moment_nm - rot.transpose() * moment,
        }
    }

    /// Wrenches of both FTS from their strain signals, with the start-up zero point, Eq. (A.1).
    pub fn wrenches(&self, r: &SensorReadings) -> [Wrench; 2] {
        let p = self.model.params();
        [
            wrench_from_strain(
                &p.fts.calibration_right,
                &r.fts_strain[0],
                &self.fts_zero[0],
            ),
            wrench_from_strain(&p.fts.calibration_left, &r.fts_strain[1], &self.fts_zero[1]),
        ]
    }

    /// The model's GCoM (Eq. 2.2) for angles `q`, the stance foot (right if `w` >= 0.5) at its
    /// planned place.
    pub fn model_gcom(&mut self, q: &Actuated, feet: &PlannedFeet<'_>, w: f64) -> DVec2 {
        self.place(q, feet, w);
        center_of_mass(&self.model, &self.kin).truncate()
    }

    fn place(&mut self, q: &Actuated, feet: &PlannedFeet<'_>, w: f64) {
        let full = to_joints(q);
        let (root, toe) = if w >= 0.5 {
            (Root::RightFoot, feet.right_toe)
        } else {
            (Root::LeftFoot, feet.left_toe)
        };
        forward_kinematics(
            &self.model,
            self.model.tree(root),
            &Pose::new(DMat3::IDENTITY, toe),
            &full,
            &mut self.kin,
        );
    }

    /// Each sensor's CoP along its sole: x in the foot frame from the toe joint [m] (negative
    /// behind it), `None` for an unloaded or defective sensor. Independent of where the feet
    /// stand: what [`super::ken`] reads heel and toe support from. The kinematics of `q` are
    /// placed only to take the foot's weight out (its direction in the foot frame depends on
    /// the posture); otherwise the foot's own geometry is enough.
    pub fn sole_cop_x(
        &mut self,
        q: &Actuated,
        w: &[Wrench; 2],
        feet: &PlannedFeet<'_>,
    ) -> [Option<f64>; 2] {
        if self.foot_weight {
            self.place(q, feet, 1.0);
        }
        let min = 0.02 * self.model.total_mass_kg * self.model.gravity();
        let sole_z = self.model.params().foot.sole_z_m;
        core::array::from_fn(|f| {
            if f == 1 && self.left_fts_defective {
                return None;
            }
            let wrench = if self.foot_weight {
                let (rot, centre) = self.sensor_frame(f);
                self.ground_part(&w[f], rot, centre, BELOW_FTS[f])
            } else {
                w[f]
            };
            // The sole lies at the toe joint's z + sole_z_m.
            let from_toe = self.centre_from_toe[f];
            cop_from_wrench(&wrench, from_toe.z - sole_z, min).map(|(x, _)| from_toe.x + x)
        })
    }

    /// The CoP the sensors can see, in the world (Eq. 2.3 over the feet, 3.4-3.5 per sensor):
    /// both feet with both sensors, the right foot alone in SSP-R. `None` when the loaded
    /// sensors read no vertical force.
    pub fn measured_cop(
        &mut self,
        q: &Actuated,
        w: &[Wrench; 2],
        phase: SupportPhase,
        feet: &PlannedFeet<'_>,
    ) -> Option<DVec2> {
        let weight = if phase == SupportPhase::LeftSupport {
            0.0
        } else {
            1.0
        };
        self.place(q, feet, weight);
        let min = 0.02 * self.model.total_mass_kg * self.model.gravity();
        let mut sum = DVec2::ZERO;
        let mut fz = 0.0;
        let sensors = if self.left_fts_defective { 1 } else { 2 };
        for f in 0..sensors {
            let (rot, centre) = self.sensor_frame(f);
            let wrench = self.cop_wrench(f, &w[f], rot, centre);
            // The gait world's ground is z = 0 (toe joints on the ground, Appendix D).
            if let Some((x, y)) = cop_from_wrench(&wrench, centre.z, min) {
                let at = centre + rot * DVec3::new(x, y, 0.0);
                sum += at.truncate() * wrench.force_n.z;
                fz += wrench.force_n.z;
            }
        }
        // Double support with the left sensor defective: the left foot carries what the right
        // one does not (static gait: the feet carry the weight), taken at its sole's centre.
        // The force split is the measurement that matters: it places the balance point
        // between the feet, and the unknown left CoP only errs in proportion to its share.
        if self.left_fts_defective && phase == SupportPhase::DoubleSupport {
            let weight_n = self.model.total_mass_kg * self.model.gravity();
            let left_n = (weight_n - fz).max(0.0);
            let outline = feet.left_outline;
            let centre = outline.iter().copied().sum::<DVec2>() / outline.len().max(1) as f64;
            sum += centre * left_n;
            fz += left_n;
        }
        (fz > min).then(|| sum / fz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::control_model::ACTUATED_COUNT;
    use crate::model::{LINK_RIGHT_FOOT, LINK_RIGHT_TOE};

    /// What the right sensor reads when the ground pushes `ground_n` up at `cop` (world) under
    /// the right foot: the ground's force and the foot's and toe's weight about the sensor
    /// centre, in the foot frame (the plant's sensor model, `plant::sensors`).
    fn right_reading(
        z: &mut ZmpEstimator,
        q: &Actuated,
        feet: &PlannedFeet<'_>,
        ground_n: f64,
        cop: DVec3,
    ) -> Wrench {
        z.place(q, feet, 1.0);
        let p = z.model.params();
        let rot = z.kin.link_rotation[LINK_RIGHT_FOOT];
        let centre = z.kin.joint_origin[1] - rot * DVec3::new(0.0, 0.0, p.fts.centre_below_ankle_m);
        let up = DVec3::new(0.0, 0.0, ground_n);
        let (mut force, mut moment) = (up, (cop - centre).cross(up));
        for link in [LINK_RIGHT_FOOT, LINK_RIGHT_TOE] {
            let w = DVec3::new(0.0, 0.0, -z.model.link_mass_kg[link] * z.model.gravity());
            force += w;
            moment += (z.kin.link_com[link] - centre).cross(w);
        }
        Wrench {
            force_n: rot.transpose() * force,
            moment_nm: rot.transpose() * moment,
        }
    }

    #[test]
    fn the_sensor_sits_where_the_foot_s_geometry_says_at_any_posture() {
        // The constant offset sole_cop_x uses without kinematics equals the one the placed
        // kinematics give at a bent posture, standing on either foot.
        let model = RobotModel::thesis();
        let mut z = ZmpEstimator::new(&model, [[0.0; 6]; 2], false);
        let q: Actuated = core::array::from_fn(|a| 0.05 * (a as f64 + 1.0).sin());
        let feet = PlannedFeet {
            right_toe: DVec3::new(0.3, -0.1, 0.0),
            left_toe: DVec3::new(0.1, 0.2, 0.0),
            left_outline: &[],
        };
        for w in [1.0, 0.0] {
            z.place(&q, &feet, w);
            for f in 0..2 {
                let (rot, centre) = z.sensor_frame(f);
                let here = rot.transpose() * (centre - z.kin.joint_origin[TOE_JOINTS[f]]);
                assert!(
                    (here - z.centre_from_toe[f]).length() < 1e-12,
                    "{f}: {here}"
                );
            }
        }
        // About 0.1 m behind the toe joint, above the sole.
        let c = z.centre_from_toe[0];
        assert!(c.x < -0.05 && c.z > 0.0, "{c}");
    }

    #[test]
    fn with_the_foot_weight_taken_out_the_cop_and_the_split_are_the_grounds() {
        let model = RobotModel::thesis();
        let q = [0.0; ACTUATED_COUNT];
        let outline = [
            DVec2::new(-0.1, 0.18),
            DVec2::new(0.1, 0.18),
            DVec2::new(0.1, 0.3),
            DVec2::new(-0.1, 0.3),
        ];
        let mut z = ZmpEstimator::new(&model, [[0.0; 6]; 2], true);
        let feet = PlannedFeet {
            right_toe: DVec3::ZERO,
            left_toe: DVec3::new(0.0, 0.24, 0.0),
            left_outline: &outline,
        };
        let cop = DVec3::new(0.03, -0.012, 0.0);
        let weight_n = model.total_mass_kg * model.gravity();
        // Right single support: the whole weight on the right foot at `cop`.
        let w = right_reading(&mut z, &q, &feet, weight_n, cop);
        let none = Wrench::default();
        let plain = z
            .measured_cop(&q, &[w, none], SupportPhase::RightSupport, &feet)
            .unwrap();
        let mut z = z.with_foot_weight(true);
        let ground = z
            .measured_cop(&q, &[w, none], SupportPhase::RightSupport, &feet)
            .unwrap();
        assert!(
            (ground - cop.truncate()).length() < 1e-9,
            "{ground} against {cop}"
        );
        // Without it the CoP is that of the rest of the robot: off by the foot's weight times
        // its centre of mass's distance from the CoP over the sensor's force, not zero.
        assert!((plain - cop.truncate()).length() > 1e-4, "{plain}");
        // Double support, left sensor defective: 90 % of the weight on the right foot, the
        // rest inferred on the left at its sole's centre (y = 0.24): the ground's split.
        let w = right_reading(&mut z, &q, &feet, 0.9 * weight_n, cop);
        let split = z
            .measured_cop(&q, &[w, none], SupportPhase::DoubleSupport, &feet)
            .unwrap();
        let expected = 0.9 * cop.y + 0.1 * 0.24;
        assert!(
            (split.y - expected).abs() < 1e-9,
            "{} against {expected}",
            split.y
        );
        // Uncompensated the left share also carries the right foot's 24 N: y too far left.
        let mut z = z.with_foot_weight(false);
        let split = z
            .measured_cop(&q, &[w, none], SupportPhase::DoubleSupport, &feet)
            .unwrap();
        assert!(split.y - expected > 0.005, "{} against {expected}", split.y);
    }
}
