//! The default plan uploaded to the library's fake vehicle in ArduPilot and PX4 mode, which
//! stores items the way each autopilot does (`riskroute::link::storage`): what a real
//! ArduCopter 4.7 did to the verified upload (issue 11) must not fail the read-back.

use crate::fake_udp::UdpVehicle;
use crate::util::*;
use riskroute::link::fake::FakeConfig;
use riskroute::link::Autopilot;
use std::path::PathBuf;

/// `riskroute plan --out` on the default scenario; the path of its `.plan`.
fn default_plan(d: &Dir) -> PathBuf {
    let out = d.join("out");
    ok(&["plan", "--out", path_str(&out)]);
    out.join("paper-6km.plan")
}

#[test]
fn verified_upload_of_the_default_plan_to_ardupilot_and_px4() {
    let d = Dir::new("link-default-plan");
    let plan = default_plan(&d);
    for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
        let v = UdpVehicle::start(FakeConfig::new(ap));
        let out = riskroute(&[
            "upload",
            "--plan",
            path_str(&plan),
            "--connect",
            &v.addr(),
            "--fence",
        ]);
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        assert_eq!(
            out.status.code(),
            Some(0),
            "{ap}: verified upload failed:\n{stdout}{stderr}"
        );
        assert!(stdout.contains("verified by read-back"), "{ap}: {stdout}");
        assert_eq!(v.with(|f| f.accepted), 2, "{ap}: mission and fence");
    }
}
