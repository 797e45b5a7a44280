//! A whole upload or download over a [`Link`], as `riskroute upload` / `download` (and `plan
//! --upload`) run it: which lists go, what is checked before anything is sent, in which order the
//! lists are cleared, uploaded, verified and read back, and what is reported.
//!
//! An upload starts from [`PreparedUpload::prepare`], which runs the safety checker: nothing
//! leaves the program without passing it. What happens as it goes (storage notes, each list's
//! progress and report) is told through [`Step`]s, for the caller to print.

use super::driver::{Link, LinkConfig, MavTransport, Vehicle};
use super::error::LinkError;
use super::outcome::UploadReport;
use super::proto::{self, ItemInt};
use super::storage;
use super::types::{Autopilot, MissionType};
use crate::mission::check::{check_mission, Violations};
use crate::mission::Mission;
use std::fmt;
use thiserror::Error;

/// What an upload sends besides the mission, and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UploadOptions {
    /// Also the geofence (inclusion boundary and no-fly exclusions), MISSION_TYPE_FENCE.
    pub fence: bool,
    /// Also the rally points, MISSION_TYPE_RALLY.
    pub rally: bool,
    /// MISSION_CLEAR_ALL each list's type first.
    pub clear: bool,
    /// Read each list back and compare it with what the autopilot keeps.
    pub verify: bool,
    /// Test aid: read each list back once more and require every field to be exactly what
    /// [`storage`] says the autopilot returns ([`storage::compare_strict`]).
    pub strict_readback: bool,
}

impl Default for UploadOptions {
    /// The mission alone, verified.
    fn default() -> Self {
        UploadOptions {
            fence: false,
            rally: false,
            clear: false,
            verify: true,
            strict_readback: false,
        }
    }
}

/// What happens during an upload or download, for the caller to show.
#[derive(Debug)]
pub enum Step<'a> {
    /// A field the autopilot will not keep as sent (a warning).
    StorageNote {
        /// The autopilot.
        autopilot: Autopilot,
        /// What it drops or rounds.
        note: &'a storage::Note,
    },
    /// A list's transfer begins with `items` to move (0 for a download: not known yet).
    Begin {
        /// The list.
        ty: MissionType,
        /// Items to move.
        items: usize,
    },
    /// `done` of `total` items moved.
    Progress {
        /// Items done.
        done: usize,
        /// Items in the list.
        total: usize,
    },
    /// The list's transfer ended (done or failed).
    End,
    /// A list was uploaded.
    Uploaded(&'a UploadReport),
    /// The vehicle refused to send a fence or rally list (no support for it): taken as empty.
    Empty {
        /// The list.
        ty: MissionType,
        /// The refusal.
        refusal: &'a LinkError,
    },
}

/// Why an upload did not start or did not finish.
#[derive(Debug, Error)]
pub enum UploadError {
    /// The mission failed the safety checker: nothing was sent.
    #[error("mission refused before upload: {}", .0.to_string().replace('\n', "; "))]
    Refused(Violations),
    /// The lists could not be made, or talking to the vehicle failed.
    #[error(transparent)]
    Link(#[from] LinkError),
}

/// A mission that passed the safety checker, ready to [`send`](PreparedUpload::send).
#[derive(Debug, Clone)]
pub struct PreparedUpload {
    mission: Mission,
    opts: UploadOptions,
}

/// What an upload achieved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Uploaded {
    /// The vehicle.
    pub vehicle: Vehicle,
    /// The address it was reached at.
    pub address: String,
    /// Each list sent and its item count as uploaded.
    pub lists: Vec<(MissionType, usize)>,
    /// Whether every list was verified by read-back.
    pub verified: bool,
}

impl fmt::Display for Uploaded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.vehicle;
        let lists: Vec<String> = self
            .lists
            .iter()
            .map(|(ty, n)| {
                // ArduPilot's mission list holds home as item 0.
                let home = if *ty == MissionType::Mission && v.autopilot == Autopilot::ArduPilot {
                    " incl. home"
                } else {
                    ""
                };
                format!("{ty} ({n} items{home})")
            })
            .collect();
        write!(
            f,
            "uploaded {} to system {} component {} ({}) via {}: {}",
            lists.join(", "),
            v.system,
            v.component,
            v.autopilot,
            self.address,
            if self.verified {
                "verified by read-back"
            } else {
                "NOT verified (--no-verify)"
            }
        )
    }
}

/// The lists `opts` select, converted for autopilot `ap`.
fn lists(
    mission: &Mission,
    opts: &UploadOptions,
    ap: Autopilot,
) -> Result<Vec<(MissionType, Vec<ItemInt>)>, LinkError> {
    let mut lists = vec![(MissionType::Mission, proto::mission_items(mission, ap)?)];
    if opts.fence {
        lists.push((MissionType::Fence, proto::fence_items(mission, ap)?));
    }
    if opts.rally {
        lists.push((MissionType::Rally, proto::rally_items(mission, ap)?));
    }
    Ok(lists)
}

impl PreparedUpload {
    /// Runs the safety checker on `mission`.
    pub fn prepare(mission: &Mission, opts: UploadOptions) -> Result<Self, UploadError> {
        check_mission(mission, None).map_err(|v| UploadError::Refused(Violations(v)))?;
        Ok(PreparedUpload {
            mission: mission.clone(),
            opts,
        })
    }

    /// Converts the lists the options select with the autopilot-independent rules (nothing is
    /// sent to a mission that cannot be), connects as `cfg` says and [`send_over`]s.
    ///
    /// [`send_over`]: PreparedUpload::send_over
    pub async fn send(
        &self,
        cfg: &LinkConfig,
        on: &mut dyn FnMut(Step<'_>),
    ) -> Result<Uploaded, LinkError> {
        lists(&self.mission, &self.opts, Autopilot::Generic)?;
        let link = Link::connect(cfg).await?;
        self.send_over(&link, &cfg.address, on).await
    }

    /// Over `link` (reached at `address`): converts the lists for the vehicle's autopilot and
    /// checks them against its storage, then per list clears it (if asked), uploads it,
    /// verifies it by read-back (if asked) and reads it back strictly (if asked).
    pub async fn send_over<T: MavTransport>(
        &self,
        link: &Link<T>,
        address: &str,
        on: &mut dyn FnMut(Step<'_>),
    ) -> Result<Uploaded, LinkError> {
        let vehicle = link.vehicle();
        let ap = vehicle.autopilot;
        let lists = lists(&self.mission, &self.opts, ap)?;
        for (_, items) in &lists {
            storage::check(items, ap)?;
            for note in storage::notes(items, ap) {
                on(Step::StorageNote {
                    autopilot: ap,
                    note: &note,
                });
            }
        }
        let mut verified = self.opts.verify;
        for (ty, items) in &lists {
            if self.opts.clear {
                link.clear(*ty, 250).await?;
            }
            on(Step::Begin {
                ty: *ty,
                items: items.len(),
            });
            let r = link
                .upload_verified(*ty, items, self.opts.verify, &mut |done, total| {
                    on(Step::Progress {
                        done: done.into(),
                        total: total.into(),
                    })
                })
                .await;
            on(Step::End);
            let report = r?;
            if self.opts.strict_readback {
                let back = link.download(*ty, &mut |_, _| {}).await?;
                storage::compare_strict(items, &back, ap).map_err(LinkError::VerifyMismatch)?;
            }
            verified &= report.verified;
            on(Step::Uploaded(&report));
        }
        Ok(Uploaded {
            vehicle,
            address: address.to_string(),
            lists: lists.iter().map(|(ty, items)| (*ty, items.len())).collect(),
            verified,
        })
    }
}

/// What a download read.
#[derive(Debug, Clone, PartialEq)]
pub struct Downloaded {
    /// The mission, fence and rally points.
    pub mission: Mission,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// Items read of the mission, fence and rally lists.
    pub counts: [usize; 3],
}

/// Connects as `cfg` says and reads the mission, fence and rally lists into one [`Mission`]. A
/// vehicle that refuses the fence or rally list (no support for it) gives an empty one.
pub async fn download(
    cfg: &LinkConfig,
    on: &mut dyn FnMut(Step<'_>),
) -> Result<Downloaded, LinkError> {
    download_over(&Link::connect(cfg).await?, on).await
}

/// [`download`] over `link`.
pub async fn download_over<T: MavTransport>(
    link: &Link<T>,
    on: &mut dyn FnMut(Step<'_>),
) -> Result<Downloaded, LinkError> {
    let vehicle = link.vehicle();
    let mut lists = Vec::new();
    for ty in [MissionType::Mission, MissionType::Fence, MissionType::Rally] {
        on(Step::Begin { ty, items: 0 });
        let r = link
            .download(ty, &mut |done, total| {
                on(Step::Progress {
                    done: done.into(),
                    total: total.into(),
                })
            })
            .await;
        on(Step::End);
        match r {
            Ok(items) => lists.push(items),
            Err(e @ LinkError::Nack(_)) if ty != MissionType::Mission => {
                on(Step::Empty { ty, refusal: &e });
                lists.push(Vec::new());
            }
            Err(e) => return Err(e),
        }
    }
    Ok(Downloaded {
        mission: proto::items_to_mission(&lists[0], &lists[1], &lists[2], vehicle.autopilot),
        vehicle,
        counts: [lists[0].len(), lists[1].len(), lists[2].len()],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::driver::tests::spawn_vehicle;
    use crate::link::fake::FakeConfig;
    use crate::link::proto::tests::sample_mission;

    /// What the steps said, one word each.
    fn record(log: &mut Vec<String>) -> impl FnMut(Step<'_>) + '_ {
        |step| {
            log.push(match step {
                Step::StorageNote { note, .. } => format!("note {note}"),
                Step::Begin { ty, items } => format!("begin {ty} {items}"),
                Step::Progress { .. } => "progress".into(),
                Step::End => "end".into(),
                Step::Uploaded(r) => format!("uploaded {r}"),
                Step::Empty { ty, .. } => format!("empty {ty}"),
            })
        }
    }

    #[tokio::test(start_paused = true)]
    async fn uploads_each_list_verified_then_downloads_them_back() {
        let (t, _done) = spawn_vehicle(FakeConfig::new(Autopilot::ArduPilot), true);
        let link = Link::over(t, &LinkConfig::new("mem")).await.unwrap();
        let m = sample_mission(5);
        let opts = UploadOptions {
            fence: true,
            rally: true,
            ..UploadOptions::default()
        };
        let mut log = Vec::new();
        let up = PreparedUpload::prepare(&m, opts).unwrap();
        let done = up
            .send_over(&link, "mem", &mut record(&mut log))
            .await
            .unwrap();
        log.retain(|l| l != "progress");
        let verified = "uploaded and ACCEPTED, read-back verified";
        assert_eq!(
            log,
            [
                "note NAV_WAYPOINT param2 (2 on 3 items) is not stored by the vehicle; ArduCopter \
                 uses its WPNAV_RADIUS parameter (cm, default 200) as the acceptance radius of \
                 every waypoint"
                    .to_string(),
                "begin mission 6".into(),
                "end".into(),
                format!("uploaded mission: 6 items {verified}"),
                "begin fence 7".into(),
                "end".into(),
                format!("uploaded fence: 7 items {verified}"),
                "begin rally 1".into(),
                "end".into(),
                format!("uploaded rally: 1 items {verified}"),
            ]
        );
        assert!(done.verified);
        assert_eq!(
            done.to_string(),
            "uploaded mission (6 items incl. home), fence (7 items), rally (1 items) to system 1 \
             component 1 (ArduPilot) via mem: verified by read-back"
        );

        let mut log = Vec::new();
        let back = download_over(&link, &mut record(&mut log)).await.unwrap();
        assert_eq!(back.counts, [6, 7, 1]);
        assert_eq!(back.mission.items.len(), m.items.len());
        assert!(log.iter().all(|l| !l.starts_with("empty")), "{log:?}");
    }

    #[test]
    fn an_unsafe_mission_is_refused_before_anything_is_sent() {
        let mut m = sample_mission(5);
        m.items[1].alt_m = 500.0;
        let e = PreparedUpload::prepare(&m, UploadOptions::default()).unwrap_err();
        assert!(matches!(e, UploadError::Refused(_)), "{e}");
        assert!(
            e.to_string().starts_with("mission refused before upload: "),
            "{e}"
        );
    }
}
