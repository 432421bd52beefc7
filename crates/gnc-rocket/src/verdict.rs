//! Landing verdicts, the thesis final-state cost and the learning reward (spec §2).
//!
//! With W the world width, H its height, (x, z) the body origin relative to the landing target
//! (the deck centre on the deck surface) and (ẋ, ż, θ, θ̇) the body's own velocity, angle and rate,
//! the thesis's normalised state is (the original's `state`)
//! s = (x/(W/2), (z − 0.01)/(W/2) − 0.03, ẋ·(W/2)/60, ż·(H/2)/60, θ, 20·θ̇/60, c₊, c₋)
//! with c₊ the contact of the +x leg (the original's `legs[0]`) and c₋ the −x leg's.
//!
//! * Thesis verdict: both legs in contact at the end = landed, one = partial, none = failed.
//! * Strict verdict: landed iff both legs are on the landing pad, the vehicle came to rest,
//!   |θ| ≤ 10°, and at first contact |ż| ≤ 2 m/s and |ẋ| ≤ 1 m/s; nothing but the legs touched.
//! * Final-state cost (the original's `compute_cost`, sign flipped): Σ wᵢ |sᵢ| + fuel used in
//!   kg, weights x 10, z 1, ẋ 5, ż 10, θ 4, θ̇ 10, each contact 1 (the contacts count against the
//!   target 0, as the original's do).
//! * Shaping: −200‖(x_n, z_n)‖ − 100‖(ẋ_n, ż_n)‖ − 1000|θ| − 30|θ̇_n| + 20(left + right)
//!   − (1 if ż > 0); reward = (Δshaping − 0.3·main − 0.3·|side|)/10, replaced by −10 on a
//!   failure and +10 on coming to rest.

use serde::{Deserialize, Serialize};

/// The thesis's normalised 8-vector (see the module docs) from the body origin's position
/// relative to the target and the body's velocity, angle and rate `rel`, and the contacts of the
/// +x and −x legs.
pub fn thesis_observation(
    rel: &[f64; 6],
    plus_x: bool,
    minus_x: bool,
    width_m: f64,
    height_m: f64,
) -> [f64; 8] {
    let hw = width_m / 2.0;
    [
        rel[0] / hw,
        (rel[1] - 0.01) / hw - 0.03,
        rel[2] * hw / 60.0,
        rel[3] * (height_m / 2.0) / 60.0,
        rel[4],
        20.0 * rel[5] / 60.0,
        f64::from(u8::from(plus_x)),
        f64::from(u8::from(minus_x)),
    ]
}

/// The thesis verdict: how many legs are in contact at the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThesisVerdict {
    /// Both legs in contact.
    Landed,
    /// One leg in contact.
    Partial,
    /// No leg in contact.
    Failed,
}

impl ThesisVerdict {
    /// From the two leg-contact flags.
    pub fn from_contacts(left: bool, right: bool) -> Self {
        match (left, right) {
            (true, true) => Self::Landed,
            (false, false) => Self::Failed,
            _ => Self::Partial,
        }
    }
}

/// Why the strict verdict is not "landed" (the first unmet condition).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StrictFailure {
    /// The episode is still running (or was cut off) without coming to rest.
    NotAtRest,
    /// The body, the nozzle or a part in the sea touched something.
    BadContact,
    /// Not both legs in contact.
    NotOnBothLegs,
    /// A foot is outside the landing pad.
    OffPad,
    /// |θ| > 10° at the end.
    Tilted,
    /// Touchdown too fast: |ż| > 2 m/s or |ẋ| > 1 m/s at first contact.
    HardTouchdown,
}

/// The strict verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StrictVerdict {
    /// All strict conditions hold.
    Landed,
    /// Not landed, with the first unmet condition.
    NotLanded(StrictFailure),
}

/// Limits of the strict verdict.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrictLimits {
    /// Maximum final |θ|, rad (default 10°).
    pub max_tilt_rad: f64,
    /// Maximum |ż| at first contact, m/s (default 2).
    pub max_touchdown_vz_m_s: f64,
    /// Maximum |ẋ| at first contact, m/s (default 1).
    pub max_touchdown_vx_m_s: f64,
}

impl Default for StrictLimits {
    fn default() -> Self {
        Self { max_tilt_rad: 10f64.to_radians(), max_touchdown_vz_m_s: 2.0, max_touchdown_vx_m_s: 1.0 }
    }
}

/// What the strict verdict looks at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrictInput {
    /// The vehicle came to rest (the episode's terminal state is rest).
    pub at_rest: bool,
    /// The body/nozzle touched anything, or any part touched the sea, during the episode.
    pub bad_contact: bool,
    /// Left and right leg contact at the end.
    pub legs: [bool; 2],
    /// Each foot is on the landing pad.
    pub feet_on_pad: [bool; 2],
    /// Final body angle, rad.
    pub theta_rad: f64,
    /// Velocity (ẋ, ż) at first leg contact, m/s; `None` if no leg ever touched.
    pub touchdown_velocity: Option<[f64; 2]>,
}

/// The strict verdict.
pub fn strict_verdict(i: &StrictInput, lim: &StrictLimits) -> StrictVerdict {
    use StrictFailure::*;
    let fail = if i.bad_contact {
        Some(BadContact)
    } else if !(i.legs[0] && i.legs[1]) {
        Some(NotOnBothLegs)
    } else if !(i.feet_on_pad[0] && i.feet_on_pad[1]) {
        Some(OffPad)
    } else if i.theta_rad.abs() > lim.max_tilt_rad {
        Some(Tilted)
    } else if i
        .touchdown_velocity
        .is_none_or(|v| v[0].abs() > lim.max_touchdown_vx_m_s || v[1].abs() > lim.max_touchdown_vz_m_s)
    {
        Some(HardTouchdown)
    } else if !i.at_rest {
        Some(NotAtRest)
    } else {
        None
    };
    fail.map_or(StrictVerdict::Landed, StrictVerdict::NotLanded)
}

/// The thesis's final-state cost of a normalised final state and the fuel used in kg (lower is
/// better; a landing on both legs costs at least 2).
pub fn final_state_cost(s_n: &[f64; 8], fuel_used_kg: f64) -> f64 {
    const W: [f64; 8] = [10.0, 1.0, 5.0, 10.0, 4.0, 10.0, 1.0, 1.0];
    (0..8).map(|i| W[i] * s_n[i].abs()).sum::<f64>() + fuel_used_kg
}

/// The thesis's shaping potential of a normalised state; `vz_up` = the vehicle is rising.
pub fn shaping(s_n: &[f64; 8], vz_up: bool) -> f64 {
    -200.0 * s_n[0].hypot(s_n[1]) - 100.0 * s_n[2].hypot(s_n[3]) - 1000.0 * s_n[4].abs() - 30.0 * s_n[5].abs()
        + 20.0 * (s_n[6] + s_n[7])
        - if vz_up { 1.0 } else { 0.0 }
}

/// How an episode step ended, for the reward.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RewardEnd {
    /// Not terminal.
    Running,
    /// Terminal failure (crash, out of bounds, tilt, sea).
    Failure,
    /// Came to rest.
    Rest,
}

/// One step's learning reward from the shaping change and the throttles (see the module docs).
pub fn reward(
    shaping_now: f64,
    shaping_prev: f64,
    main_throttle: f64,
    side_throttle: f64,
    end: RewardEnd,
) -> f64 {
    match end {
        RewardEnd::Failure => -10.0,
        RewardEnd::Rest => 10.0,
        RewardEnd::Running => {
            (shaping_now - shaping_prev - 0.3 * main_throttle - 0.3 * side_throttle.abs()) / 10.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn good() -> StrictInput {
        StrictInput {
            at_rest: true,
            bad_contact: false,
            legs: [true, true],
            feet_on_pad: [true, true],
            theta_rad: 0.05,
            touchdown_velocity: Some([0.5, -1.5]),
        }
    }

    #[test]
    fn strict_verdict_checks_each_condition() {
        let lim = StrictLimits::default();
        assert_eq!(strict_verdict(&good(), &lim), StrictVerdict::Landed);
        let cases: [(fn(&mut StrictInput), StrictFailure); 6] = [
            (|i| i.at_rest = false, StrictFailure::NotAtRest),
            (|i| i.bad_contact = true, StrictFailure::BadContact),
            (|i| i.legs[1] = false, StrictFailure::NotOnBothLegs),
            (|i| i.feet_on_pad[0] = false, StrictFailure::OffPad),
            (|i| i.theta_rad = -0.2, StrictFailure::Tilted),
            (|i| i.touchdown_velocity = Some([0.0, -2.5]), StrictFailure::HardTouchdown),
        ];
        for (edit, want) in cases {
            let mut i = good();
            edit(&mut i);
            assert_eq!(strict_verdict(&i, &lim), StrictVerdict::NotLanded(want));
        }
        let mut i = good();
        i.touchdown_velocity = Some([1.2, -0.1]);
        assert_eq!(strict_verdict(&i, &lim), StrictVerdict::NotLanded(StrictFailure::HardTouchdown));
    }

    #[test]
    fn thesis_verdict_counts_legs() {
        assert_eq!(ThesisVerdict::from_contacts(true, true), ThesisVerdict::Landed);
        assert_eq!(ThesisVerdict::from_contacts(false, true), ThesisVerdict::Partial);
        assert_eq!(ThesisVerdict::from_contacts(false, false), ThesisVerdict::Failed);
    }

    #[test]
    fn cost_is_weighted_and_counts_contacts_and_fuel_kg() {
        let at = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0];
        assert_eq!(final_state_cost(&at, 0.0), 2.0);
        let mut s = at;
        s[0] = -0.1;
        s[3] = 0.2;
        s[7] = 0.0;
        assert!((final_state_cost(&s, 2.5) - (1.0 + 2.0 + 1.0 + 2.5)).abs() < 1e-12);
    }

    #[test]
    fn reward_is_shaping_difference_minus_fuel_terms() {
        let r = reward(-50.0, -60.0, 1.0, -0.5, RewardEnd::Running);
        assert!((r - (10.0 - 0.3 - 0.15) / 10.0).abs() < 1e-12);
        assert_eq!(reward(0.0, 0.0, 0.0, 0.0, RewardEnd::Failure), -10.0);
        assert_eq!(reward(0.0, 0.0, 0.0, 0.0, RewardEnd::Rest), 10.0);
        let s = [0.3, 0.4, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        assert!((shaping(&s, true) - (-200.0 * 0.5 + 20.0 - 1.0)).abs() < 1e-12);
    }
}
