//! What an upload achieved, told honestly (issue 11): "uploaded and ACCEPTED", "read-back
//! verified", "read-back failed (on the vehicle, unverified)", and the unclear end where every
//! item was sent but the vehicle answered MAV_MISSION_ERROR instead of ACCEPTED, which only the
//! read-back can settle. Pure: [`settle`] takes the upload's end and the read-back result; the
//! driver and the simulated-link tests both use it.

use super::error::LinkError;
use super::proto::ItemInt;
use super::storage;
use super::transfer::Outcome;
use super::types::{Autopilot, MissionType};
use std::fmt;

/// How the vehicle ended an upload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ack {
    /// MISSION_ACK ACCEPTED.
    Accepted,
    /// Every item was sent, then the vehicle answered `result` (ERROR): see
    /// [`Outcome::Unconfirmed`].
    Unconfirmed {
        /// MAV_MISSION_RESULT name.
        result: String,
    },
}

impl Ack {
    /// From a finished [`Upload`](super::transfer::Upload)'s outcome.
    pub fn from_outcome(o: &Outcome) -> Option<Ack> {
        match o {
            Outcome::Uploaded { .. } => Some(Ack::Accepted),
            Outcome::Unconfirmed { result, .. } => Some(Ack::Unconfirmed {
                result: result.clone(),
            }),
            _ => None,
        }
    }
}

/// What is known of one uploaded list.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UploadReport {
    /// The list.
    pub ty: MissionType,
    /// Items sent.
    pub count: usize,
    /// How the upload ended.
    pub ack: Ack,
    /// Whether the read-back matched (false: not verified, on request).
    pub verified: bool,
}

impl fmt::Display for UploadReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {} items ", self.ty, self.count)?;
        match &self.ack {
            Ack::Accepted => f.write_str("uploaded and ACCEPTED")?,
            Ack::Unconfirmed { result } => write!(
                f,
                "uploaded; the vehicle answered MAV_MISSION_{result} instead of ACCEPTED after \
                 the last item (its ACCEPTED was lost)"
            )?,
        }
        f.write_str(if self.verified {
            ", read-back verified"
        } else {
            ", NOT verified (--no-verify)"
        })
    }
}

/// Settles an upload of `sent` as `ty` that ended with `ack`, given the read-back of the
/// vehicle's list (`None`: verification was not asked for).
///
/// | ack | read-back | result |
/// |---|---|---|
/// | ACCEPTED | not asked | `Ok`, not verified |
/// | ACCEPTED | matches | `Ok`, verified |
/// | any | differs | [`LinkError::VerifyMismatch`] (exit 13) |
/// | ACCEPTED | failed | [`LinkError::ReadbackFailed`] (exit 16): on the vehicle, unverified |
/// | unclear | matches | `Ok`, verified (the vehicle holds exactly the list) |
/// | unclear | not asked / failed | [`LinkError::Unconfirmed`] (exit 17): probably stored |
pub fn settle(
    ty: MissionType,
    sent: &[ItemInt],
    ack: Ack,
    readback: Option<Result<Vec<ItemInt>, LinkError>>,
    ap: Autopilot,
) -> Result<UploadReport, LinkError> {
    let report = |verified| UploadReport {
        ty,
        count: sent.len(),
        ack: ack.clone(),
        verified,
    };
    let unclear = match &ack {
        Ack::Accepted => None,
        Ack::Unconfirmed { result } => Some(result.clone()),
    };
    match (readback, unclear) {
        (None, None) => Ok(report(false)),
        (None, Some(result)) => Err(LinkError::Unconfirmed {
            ty,
            result,
            readback: None,
        }),
        (Some(Err(e)), None) => Err(LinkError::ReadbackFailed {
            ty,
            source: Box::new(e),
        }),
        (Some(Err(e)), Some(result)) => Err(LinkError::Unconfirmed {
            ty,
            result,
            readback: Some(Box::new(e)),
        }),
        (Some(Ok(back)), unclear) => match storage::compare(sent, &back, ap) {
            Ok(()) => Ok(report(true)),
            Err(diff) => Err(LinkError::VerifyMismatch(match unclear {
                None => diff,
                Some(r) => format!(
                    "{diff} (the upload had ended unclearly: MAV_MISSION_{r} after the last item)"
                ),
            })),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::error::TransferError;
    use crate::link::proto::{mission_items, tests::sample_mission};

    fn timeout() -> LinkError {
        LinkError::Timeout {
            error: TransferError::Timeout {
                waiting_for: "MISSION_ITEM 24 of 39".into(),
                attempts: 6,
                mission_type: MissionType::Mission,
            },
            signed_frames: 0,
        }
    }

    #[test]
    fn every_row_of_the_table() {
        let ap = Autopilot::Px4;
        let sent = mission_items(&sample_mission(5), ap).unwrap();
        let ty = MissionType::Mission;
        let unclear = || Ack::Unconfirmed {
            result: "ERROR".into(),
        };
        let mut wrong = sent.clone();
        wrong[2].x += 1;
        let r = settle(ty, &sent, Ack::Accepted, None, ap).unwrap();
        assert_eq!(
            r.to_string(),
            "mission: 5 items uploaded and ACCEPTED, NOT verified (--no-verify)"
        );
        let r = settle(ty, &sent, Ack::Accepted, Some(Ok(sent.clone())), ap).unwrap();
        assert_eq!(
            r.to_string(),
            "mission: 5 items uploaded and ACCEPTED, read-back verified"
        );
        let e = settle(ty, &sent, Ack::Accepted, Some(Ok(wrong.clone())), ap).unwrap_err();
        assert_eq!(e.exit_code(), 13);
        let e = settle(ty, &sent, Ack::Accepted, Some(Err(timeout())), ap).unwrap_err();
        assert_eq!(e.exit_code(), 16);
        let chain = format!("{:#}", anyhow::Error::new(e));
        assert_eq!(
            chain,
            "mission read-back failed (the mission is on the vehicle, ACCEPTED, but \
             unverified): timeout: MISSION_ITEM 24 of 39 (6 attempts, mission)"
        );
        let r = settle(ty, &sent, unclear(), Some(Ok(sent.clone())), ap).unwrap();
        assert!(
            r.verified
                && r.to_string()
                    .contains("MAV_MISSION_ERROR instead of ACCEPTED")
        );
        let e = settle(ty, &sent, unclear(), Some(Ok(wrong)), ap).unwrap_err();
        assert_eq!(e.exit_code(), 13);
        assert!(e.to_string().contains("ended unclearly"), "{e}");
        let e = settle(ty, &sent, unclear(), None, ap).unwrap_err();
        assert_eq!(e.exit_code(), 17);
        assert!(
            e.to_string().contains("probably stored, not verified"),
            "{e}"
        );
        let e = settle(ty, &sent, unclear(), Some(Err(timeout())), ap).unwrap_err();
        assert_eq!(e.exit_code(), 17);
        let chain = format!("{:#}", anyhow::Error::new(e));
        assert!(
            chain.ends_with(
                "the read-back failed: timeout: MISSION_ITEM 24 of 39 (6 attempts, mission)"
            ),
            "{chain}"
        );
    }
}
