//! The default plan uploaded to the library's fake vehicle in ArduPilot and PX4 mode, which
//! stores items the way each autopilot does (`riskroute::link::storage`): what a real
//! ArduCopter 4.7 did to the verified upload (issue 11) must not fail the read-back.

use crate::fake_udp::UdpVehicle;
use crate::util::*;
use riskroute::link::fake::{simulate_verified, FakeAutopilot, FakeConfig, NetConfig};
use riskroute::link::{monitor, proto, Autopilot, ItemInt, MissionType, RetryPolicy};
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

/// The default plan's mission (and fence) as ArduPilot wire items.
fn default_items(d: &Dir) -> (Vec<ItemInt>, Vec<ItemInt>) {
    let text = std::fs::read_to_string(default_plan(d)).unwrap();
    let m = riskroute::export::plan_file::read_plan(&text).unwrap();
    let ap = Autopilot::ArduPilot;
    (
        proto::mission_items(&m, ap).unwrap(),
        proto::fence_items(&m, ap).unwrap(),
    )
}

fn lossy(percent: u32) -> NetConfig {
    NetConfig {
        loss_up: percent,
        loss_down: percent,
        latency_ms: 5,
        ..NetConfig::default()
    }
}

#[test]
fn at_10_percent_loss_every_verified_upload_of_the_default_mission_succeeds() {
    // Issue 11 "done means": ArduPilot mode, 10 % loss each way, default settings, >= 20 runs.
    let d = Dir::new("link-loss10");
    let (mission, fence) = default_items(&d);
    for seed in 0..24u64 {
        let mut v = FakeAutopilot::new(FakeConfig::new(Autopilot::ArduPilot));
        for (ty, items) in [
            (MissionType::Mission, &mission),
            (MissionType::Fence, &fence),
        ] {
            let (r, _, t_ms) =
                simulate_verified(&mut v, ty, items, lossy(10), seed, RetryPolicy::default());
            let report = r.unwrap_or_else(|e| panic!("seed {seed} {ty}: {e}"));
            assert!(report.verified, "seed {seed} {ty}");
            assert!(t_ms < 120_000, "seed {seed} {ty}: {t_ms} ms");
        }
    }
}

#[test]
fn at_30_percent_loss_no_run_ends_in_a_refusal_for_a_mission_the_vehicle_holds() {
    let d = Dir::new("link-loss30");
    let (mission, _) = default_items(&d);
    for retries in [RetryPolicy::default().retries, 30] {
        let policy = RetryPolicy {
            retries,
            ..RetryPolicy::default()
        };
        refusals_only_for_missions_not_held(&mission, policy);
    }
}

/// 30 seeded verified uploads at 30 % loss each way; no NACK (exit 12) for a mission the vehicle
/// holds, no "verified" for one it does not; prints the outcomes.
fn refusals_only_for_missions_not_held(mission: &[ItemInt], policy: RetryPolicy) {
    let mut outcomes = std::collections::BTreeMap::<String, usize>::new();
    for seed in 0..30u64 {
        let mut v = FakeAutopilot::new(FakeConfig::new(Autopilot::ArduPilot));
        let (r, _, _) = simulate_verified(
            &mut v,
            MissionType::Mission,
            mission,
            lossy(30),
            seed,
            policy,
        );
        let holds = v.stored.get(&MissionType::Mission).is_some_and(|s| {
            s.len() == mission.len() && s.iter().zip(mission).all(|(a, b)| monitor::same_item(a, b))
        });
        let key = match &r {
            Ok(rep) => {
                assert!(
                    holds,
                    "seed {seed}: verified, but the vehicle does not hold it"
                );
                format!("exit 0 ({:?})", rep.ack)
            }
            Err(e) => {
                if e.exit_code() == 12 {
                    assert!(
                        !holds,
                        "seed {seed}: refusal reported, but the vehicle holds the mission: {e}"
                    );
                }
                format!("exit {}", e.exit_code())
            }
        };
        *outcomes.entry(key).or_default() += 1;
    }
    eprintln!(
        "30 % loss, --retries {}, 30 runs: {outcomes:?}",
        policy.retries
    );
    assert!(
        outcomes
            .iter()
            .filter(|(k, _)| k.starts_with("exit 0"))
            .map(|(_, n)| n)
            .sum::<usize>()
            > 0
    );
}
