//! The balance point the controller can see (Section 6.2): the measured centre of pressure from
//! the force-torque sensors (Eq. 2.3, 3.4-3.5), or the model GCoM (Eq. 2.2) from the estimated
//! angles, with the stance foot at its planned place.
//!
//! Which of them a phase uses is [`super::phase::zmp_source`]; this module computes them, with
//! every input passed in: the sensors' wrenches, the estimated angles and the planned feet.

use crate::dynamics::control_model::{Actuated, to_joints};
use crate::fts::wrench_from_strain;
use crate::kinematics::{
    KinematicsData, Root, Wrench, center_of_mass, cop_from_wrench, forward_kinematics,
};
use crate::math::{Pose, Vec6};
use crate::model::{LINK_LEFT_FOOT, LINK_RIGHT_FOOT, RobotModel};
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
    kin: KinematicsData,
}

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
        Self {
            model: model.clone(),
            fts_zero,
            left_fts_defective,
            kin: KinematicsData::default(),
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
        let p = self.model.params();
        let min = 0.02 * self.model.total_mass_kg * self.model.gravity();
        let mut sum = DVec2::ZERO;
        let mut fz = 0.0;
        let sensors: &[(usize, usize, usize)] = if self.left_fts_defective {
            &[(0, 1, LINK_RIGHT_FOOT)]
        } else {
            &[(0, 1, LINK_RIGHT_FOOT), (1, 12, LINK_LEFT_FOOT)]
        };
        for &(f, ankle, link) in sensors {
            let rot = self.kin.link_rotation[link];
            let centre = self.kin.joint_origin[ankle]
                - rot * DVec3::new(0.0, 0.0, p.fts.centre_below_ankle_m);
            // The gait world's ground is z = 0 (toe joints on the ground, Appendix D).
            if let Some((x, y)) = cop_from_wrench(&w[f], centre.z, min) {
                let at = centre + rot * DVec3::new(x, y, 0.0);
                sum += at.truncate() * w[f].force_n.z;
                fz += w[f].force_n.z;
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
