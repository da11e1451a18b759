//! `aaubot model` and `aaubot inspect`: the model's tables and one posture's geometry.

use aaubot_core::kinematics::{
    JointVector, KinematicsData, Root, center_of_mass, forward_kinematics, ground_center_of_mass,
};
use aaubot_core::math::Pose;
use aaubot_core::model::{LINK_PELVIS, LINK_RIGHT_TOE, NUM_JOINTS, RobotModel};
use aaubot_core::support::{Foot, foot_corners, signed_distance, support_polygon};
use aaubot_core::{DVec3, ik::PostureIk};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// A vector as a JSON array [x, y, z].
pub(crate) fn v3(v: DVec3) -> Value {
    json!([v.x, v.y, v.z])
}

/// CoM at the zero pose in the SSP-R frame and in the pelvis frame.
pub fn zero_pose_com(model: &RobotModel) -> (DVec3, DVec3) {
    let mut d = KinematicsData::default();
    forward_kinematics(
        model,
        model.tree(Root::RightFoot),
        &Pose::IDENTITY,
        &[0.0; NUM_JOINTS],
        &mut d,
    );
    let com = center_of_mass(model, &d);
    (com, d.link_pose(LINK_PELVIS).inverse_transform_point(com))
}

/// The JSON of `aaubot model --json`; its `params` key can be read back with `--params`.
pub fn model_json(model: &RobotModel) -> Value {
    let (com_r, com_p) = zero_pose_com(model);
    let p = model.params();
    let joints: Vec<Value> = p
        .joints
        .iter()
        .enumerate()
        .map(|(j, jp)| {
            let drive = model.drive(j);
            json!({
                "number": jp.number,
                "name": jp.name,
                "label": model.joint_label(j),
                "axis": jp.axis.name(),
                "parent_link": jp.parent_link,
                "child_link": jp.child_link,
                "actuated": drive.is_some(),
                "motors": drive.map_or(0, |d| d.motors_per_joint),
                "gear_ratio": model.gear_ratio[j],
                "lower_rad": jp.lower_rad,
                "upper_rad": jp.upper_rad,
                "limit_source": jp.limit_source,
                "epos_ids": jp.epos_ids,
                "can_bus": jp.can_bus,
                "origin_zero_pose_ssp_r": v3(model.joint_zero_m[j]),
            })
        })
        .collect();
    let links: Vec<Value> = p
        .links
        .iter()
        .enumerate()
        .map(|(k, lp)| {
            json!({
                "number": lp.number,
                "name": lp.name,
                "mass_kg": model.link_mass_kg[k],
                "drawing_mass_kg": lp.mass_kg,
                "inertia_diag_kgm2": v3(model.link_inertia_kgm2[k]),
                "com_zero_pose_ssp_r": v3(model.link_com_zero_m[k]),
            })
        })
        .collect();
    json!({
        "total_mass_kg": model.total_mass_kg,
        "com_zero_pose_ssp_r": v3(com_r),
        "com_zero_pose_pelvis": v3(com_p),
        "joints": joints,
        "links": links,
        "params": p,
    })
}

/// The human-readable tables of `aaubot model`.
pub fn model_text(model: &RobotModel) -> String {
    let (com_r, com_p) = zero_pose_com(model);
    let p = model.params();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "AAU-BOT1 model: {} joints, {} links",
        p.joints.len(),
        p.links.len()
    );
    let _ = writeln!(
        s,
        "total mass {:.3} kg (drawing {:.3} kg, corrected as Section 5.3.1)",
        model.total_mass_kg,
        p.links.iter().map(|l| l.mass_kg).sum::<f64>()
    );
    let _ = writeln!(
        s,
        "CoM at zero pose: SSP-R [{:.4}, {:.4}, {:.4}] m, pelvis [{:.4}, {:.4}, {:.4}] m",
        com_r.x, com_r.y, com_r.z, com_p.x, com_p.y, com_p.z
    );
    let _ = writeln!(
        s,
        "\n{:<22} {:>4} {:>9} {:>9} {:>6} {:>6} {:>9} {:>4}",
        "joint", "axis", "lower deg", "upper deg", "gear", "motors", "EPOS", "bus"
    );
    for (j, jp) in p.joints.iter().enumerate() {
        let epos: Vec<String> = jp.epos_ids.iter().map(u8::to_string).collect();
        let _ = writeln!(
            s,
            "{:<22} {:>4} {:>9.2} {:>9.2} {:>6} {:>6} {:>9} {:>4}{}",
            model.joint_label(j),
            jp.axis.name(),
            jp.lower_rad.to_degrees(),
            jp.upper_rad.to_degrees(),
            model.gear_ratio[j],
            model.drive(j).map_or(0, |d| d.motors_per_joint),
            if epos.is_empty() {
                "-".into()
            } else {
                epos.join(",")
            },
            jp.can_bus.map_or("-".into(), |b| b.to_string()),
            if matches!(jp.limit_source, aaubot_core::model::LimitSource::Chosen) {
                "  (limits chosen)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(
        s,
        "\n{:<26} {:>8} {:>28} {:>30}",
        "link", "mass kg", "inertia diag kgm^2", "CoM zero pose SSP-R m"
    );
    for (k, _) in p.links.iter().enumerate() {
        let i = model.link_inertia_kgm2[k];
        let c = model.link_com_zero_m[k];
        let _ = writeln!(
            s,
            "{:<26} {:>8.3} {:>9.5} {:>9.5} {:>8.5} {:>9.4} {:>9.4} {:>9.4}",
            model.link_label(k),
            model.link_mass_kg[k],
            i.x,
            i.y,
            i.z,
            c.x,
            c.y,
            c.z
        );
    }
    s
}

/// Frames `aaubot inspect` can report in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    /// SSP-R body frame: right toe joint, right foot flat (Table 5.2).
    SspR,
    /// SSP-L body frame: left toe joint, left foot flat (Table 5.3).
    SspL,
    /// Pelvis frame, the SSP-R world seen from the pelvis centre.
    Pelvis,
    /// The floating-base simulation model: kinematics in the pelvis frame, 25-coordinate dynamics.
    Floating,
}

impl Frame {
    /// Parses `ssp-r`, `ssp-l`, `pelvis`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "ssp-r" => Ok(Frame::SspR),
            "ssp-l" => Ok(Frame::SspL),
            "pelvis" => Ok(Frame::Pelvis),
            "floating" => Ok(Frame::Floating),
            other => Err(format!(
                "unknown frame {other:?}: use ssp-r, ssp-l, pelvis or floating"
            )),
        }
    }

    /// The frame's name as given on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Frame::SspR => "ssp-r",
            Frame::SspL => "ssp-l",
            Frame::Pelvis => "pelvis",
            Frame::Floating => "floating",
        }
    }
}

/// Parses `--q` (19 comma-separated angles in rad, thesis order).
pub fn parse_q(s: &str) -> Result<JointVector, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != NUM_JOINTS {
        return Err(format!(
            "--q needs {NUM_JOINTS} comma-separated angles (rad, theta_1..theta_19), got {}",
            parts.len()
        ));
    }
    let mut q = [0.0; NUM_JOINTS];
    for (j, p) in parts.iter().enumerate() {
        q[j] = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("--q: angle {} ({p:?}) is not a finite number", j + 1))?;
    }
    Ok(q)
}

/// The dynamics of posture `q` with joint rates `qd` for the frame's model: the 17-joint control
/// model of the stance foot (ssp-r, ssp-l) or the 25-coordinate floating model (floating), the
/// root level (foot flat, pelvis level). `None` for the pelvis frame (kinematics only).
/// `qd`: 19 joint rates in thesis order (the base at rest), or 25 floating coordinates.
pub fn dynamics_json(
    model: &RobotModel,
    frame: Frame,
    q: &JointVector,
    qd: &[f64],
) -> Result<Option<Value>, String> {
    use aaubot_core::dynamics::{DofMatrix, DynData, DynKind, DynModel, MAX_DOF};
    let kind = match frame {
        Frame::SspR => DynKind::RightFoot,
        Frame::SspL => DynKind::LeftFoot,
        Frame::Floating => DynKind::Floating,
        Frame::Pelvis => return Ok(None),
    };
    let dm = DynModel::new(model, kind);
    let n = dm.dof();
    let mut v = [0.0; MAX_DOF];
    match qd.len() {
        NUM_JOINTS => {
            for (k, j) in dm.coordinate_joints().iter().enumerate() {
                v[dm.base_dof() + k] = qd[*j];
            }
        }
        len if len == n => v[..n].copy_from_slice(qd),
        len => {
            return Err(format!(
                "--qd needs {NUM_JOINTS} joint rates (or {n} coordinates for this model), got {len}"
            ));
        }
    }
    let mut data = DynData::default();
    let mut m = DofMatrix::zeros(n);
    dm.crba(q, &mut data, &mut m);
    let (mut cor, mut grav) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
    let level = aaubot_core::DMat3::IDENTITY;
    dm.velocity_term(&level, q, &v[..n], &mut data, &mut cor[..n]);
    dm.gravity_term(&level, q, &mut data, &mut grav[..n]);
    let rows: Vec<Vec<f64>> = (0..n).map(|r| m.a[r][..n].to_vec()).collect();
    Ok(Some(json!({
        "coordinates": dm.coordinate_names(),
        "mass_matrix": rows,
        "coriolis": cor[..n].to_vec(),
        "gravity": grav[..n].to_vec(),
        "qd": v[..n].to_vec(),
    })))
}

/// The geometry of posture `q`, as `aaubot inspect --json` prints it.
pub fn inspect_json(model: &RobotModel, q: &JointVector, frame: Frame) -> Value {
    // Kinematics in the stance foot's world (ground z = sole height), then into `frame`.
    let root = if frame == Frame::SspL {
        Root::LeftFoot
    } else {
        Root::RightFoot
    };
    let mut d = KinematicsData::default();
    forward_kinematics(model, model.tree(root), &Pose::IDENTITY, q, &mut d);
    let ground_z = model.params().foot.sole_z_m;
    let com = center_of_mass(model, &d);
    let gcom = ground_center_of_mass(com, ground_z);
    let hull = support_polygon(model, &d, ground_z, 1e-3);
    let margin = signed_distance(&hull, gcom.truncate());
    let to_frame = match frame {
        Frame::Pelvis | Frame::Floating => d.link_pose(LINK_PELVIS).inverse(),
        _ => Pose::IDENTITY,
    };
    let tp = |p: DVec3| v3(to_frame.transform_point(p));
    let corners = |f: Foot| {
        foot_corners(model, &d, f)
            .iter()
            .map(|p| tp(*p))
            .collect::<Vec<_>>()
    };
    let limits = PostureIk::new(model).ok().map(|ik| ik.check_limits(q, 0.0));
    json!({
        "frame": frame.name(),
        "q": q.to_vec(),
        "ground_z_m": ground_z,
        "com": tp(com),
        "gcom": tp(gcom),
        "joint_origins": d.joint_origin.iter().map(|p| tp(*p)).collect::<Vec<_>>(),
        "link_coms": d.link_com.iter().map(|p| tp(*p)).collect::<Vec<_>>(),
        "foot_corners": { "right": corners(Foot::Right), "left": corners(Foot::Left) },
        "support_polygon": hull.iter().map(|p| tp(DVec3::new(p.x, p.y, ground_z))).collect::<Vec<_>>(),
        "stability_margin_m": if margin.is_finite() { json!(margin) } else { Value::Null },
        "within_limits": limits.map(|r| r.is_ok()),
        "limit_violation": limits.and_then(|r| r.err()).map(|e| e.to_string()),
        "root_link": if root == Root::RightFoot { LINK_RIGHT_TOE + 1 } else { 15 },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q_parsing_is_strict() {
        let ok = vec!["0"; 19].join(",");
        assert_eq!(parse_q(&ok).unwrap(), [0.0; 19]);
        assert!(parse_q("0,0").unwrap_err().contains("19"));
        let bad = format!("{},x", vec!["0"; 18].join(","));
        assert!(parse_q(&bad).unwrap_err().contains("angle 19"));
        let nan = format!("{},NaN", vec!["0"; 18].join(","));
        assert!(parse_q(&nan).is_err());
    }

    #[test]
    fn zero_pose_stands_on_both_feet_with_positive_margin() {
        let m = RobotModel::thesis();
        let v = inspect_json(&m, &[0.0; 19], Frame::SspR);
        let margin = v["stability_margin_m"].as_f64().unwrap();
        assert!(margin > 0.05, "{margin}");
        assert!(v["support_polygon"].as_array().unwrap().len() >= 6);
        // The same posture seen from the left foot has the same margin (both feet flat).
        let l = inspect_json(&m, &[0.0; 19], Frame::SspL);
        assert!((l["stability_margin_m"].as_f64().unwrap() - margin).abs() < 1e-12);
    }
}
