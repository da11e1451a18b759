use super::*;

#[test]
fn debug_mass() {
    let model = RobotModel::thesis();
    let spec = scenario("mass-to-torso").unwrap();
    let run = ClosedLoop::new(&model, spec, &LoopSettings::default()).unwrap();
    let pm = run.plant.model().clone();
    let mut out = alloc::vec::Vec::new();
    for t in [0.0, 3.0, 6.0, 9.0, 12.0] {
        let k = (t * 250.0) as usize;
        let q = run.refs[k].sample.q;
        let (_, left) = run.plan.feet(t);
        let mut kin = KinematicsData::default();
        forward_kinematics(
            &model,
            model.tree(Root::LeftFoot),
            &Pose::new(DMat3::IDENTITY, left),
            &q,
            &mut kin,
        );
        let a = center_of_mass(&model, &kin);
        forward_kinematics(
            &pm,
            pm.tree(Root::LeftFoot),
            &Pose::new(DMat3::IDENTITY, left),
            &q,
            &mut kin,
        );
        let b = center_of_mass(&pm, &kin);
        out.push((t, a.y, b.y, b.y - a.y));
    }
    panic!(
        "{out:?} masses nominal {:?} plant {:?}",
        model.link_mass_kg, pm.link_mass_kg
    );
}
