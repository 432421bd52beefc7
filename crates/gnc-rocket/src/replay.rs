//! Episode replay: record the poses of every part, the thrusts and the barge each step, save as
//! JSON, and render one self-contained HTML page (from a minijinja template) that animates it on
//! a canvas (plume length proportional to thrust) with play/pause, a time slider and a telemetry
//! strip — or several runs of one case with a selector ([`to_html_runs`]).
//!
//! ```
//! use gnc_rocket::replay::{Episode, to_html};
//! use gnc_rocket::world::{Actuation, RocketWorld};
//! use gnc_rocket::params::{Preset, VehicleParams, WorldParams};
//! let mut w =
//!     RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), Preset::Thesis, 16.5, 20.0).unwrap();
//! let mut ep = Episode::new(&w);
//! for _ in 0..10 {
//!     w.step(&Actuation { main: 0.5, ..Actuation::off() });
//!     ep.record(&w);
//! }
//! let json = ep.to_json();
//! let back = Episode::from_json(&json).unwrap();
//! assert_eq!(back.frames.len(), 11);
//! assert!(to_html(&back).contains("<canvas"));
//! ```

use crate::world::{Contacts, Pose2d, RocketWorld};
use serde::{Deserialize, Serialize};

/// Format version written by this crate (2: the nozzle pose is its base, the original's origin).
pub const FORMAT_VERSION: u32 = 2;

/// Geometry needed to draw the scene, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// World width, m.
    pub width_m: f64,
    /// World height, m.
    pub height_m: f64,
    /// Sea level, m.
    pub sea_level_m: f64,
    /// Deck width, m.
    pub deck_width_m: f64,
    /// Barge hull height (deck to sea), m.
    pub hull_height_m: f64,
    /// Landing pad fraction of the deck.
    pub pad_fraction: f64,
    /// Body width, height, m.
    pub body_m: [f64; 2],
    /// Leg width, length, m.
    pub leg_m: [f64; 2],
    /// Nozzle width, length, m.
    pub nozzle_m: [f64; 2],
    /// Side thruster height above the base, m.
    pub side_thruster_height_m: f64,
    /// Full main thrust, N.
    pub main_full_n: f64,
    /// Full side thrust, N.
    pub side_full_n: f64,
}

/// One recorded instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Frame {
    /// Time, s.
    pub t: f64,
    /// Body pose (origin at its bottom centre).
    pub body: Pose2d,
    /// Leg poses (origin at each leg's centre) [left, right].
    pub legs: [Pose2d; 2],
    /// Nozzle pose (origin at its centre).
    pub nozzle: Pose2d,
    /// Barge pose (origin at the deck centre).
    pub barge: Pose2d,
    /// Main engine force during the step that ended here, N.
    pub main_n: f64,
    /// Side thruster force (signed), N.
    pub side_n: f64,
    /// Fuel left, kg.
    pub fuel_kg: f64,
    /// Contacts.
    pub contacts: Contacts,
}

impl Geometry {
    /// The geometry of `w`'s scene.
    pub fn of(w: &RocketWorld) -> Self {
        let (wp, vp) = (w.world_params(), w.vehicle_params());
        Self {
            width_m: wp.width_m,
            height_m: wp.height_m,
            sea_level_m: wp.sea_level_m,
            deck_width_m: wp.deck_width_m(),
            hull_height_m: wp.deck_height_m - wp.sea_level_m,
            pad_fraction: wp.pad_fraction,
            body_m: [vp.body_width_m, vp.body_height_m],
            leg_m: [vp.leg_width_m, vp.leg_length_m],
            nozzle_m: [vp.nozzle_width_m, vp.nozzle_length_m],
            side_thruster_height_m: vp.side_thruster_height_m,
            main_full_n: vp.main_thrust_n,
            side_full_n: vp.side_thrust_n,
        }
    }
}

impl Frame {
    /// `w`'s current state, with the engine forces `main_n` and `side_n` (N) of the step that
    /// ended here.
    pub fn of(w: &RocketWorld, main_n: f64, side_n: f64) -> Self {
        Self {
            t: w.time_s(),
            body: w.body_pose(),
            legs: w.leg_poses(),
            nozzle: w.nozzle_pose(),
            barge: w.barge_pose(),
            main_n,
            side_n,
            fuel_kg: w.fuel_kg(),
            contacts: w.contacts(),
        }
    }
}

/// A recorded episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Step between frames, s.
    pub dt_s: f64,
    /// Scene geometry.
    pub geometry: Geometry,
    /// Frames in time order.
    pub frames: Vec<Frame>,
    /// Free-form label of the outcome (verdicts), shown on the page.
    pub label: String,
}

/// Errors reading an episode.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Not valid episode JSON.
    #[error("not an episode file: {0}")]
    Parse(#[from] serde_json::Error),
    /// Wrong format version.
    #[error("episode format version {found}, this build reads version {FORMAT_VERSION}")]
    Version {
        /// Version found.
        found: u32,
    },
    /// Structurally invalid content.
    #[error("invalid episode: {0}")]
    Invalid(String),
}

impl Episode {
    /// An episode whose first frame is the world's current state.
    pub fn new(w: &RocketWorld) -> Self {
        let mut e = Self {
            version: FORMAT_VERSION,
            dt_s: w.world_params().dt_s,
            geometry: Geometry::of(w),
            frames: Vec::new(),
            label: String::new(),
        };
        e.frames.push(Frame::of(w, 0.0, 0.0));
        e
    }

    /// Append the world's state after a step (with the forces of that step).
    pub fn record(&mut self, w: &RocketWorld) {
        let t = w.last_thrust();
        self.frames.push(Frame::of(w, t.main_n, t.side_n));
    }

    /// JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Parse and validate JSON text.
    ///
    /// # Errors
    /// Malformed JSON, another format version, or invalid content ([`Episode::validate`]).
    pub fn from_json(text: &str) -> Result<Self, ReplayError> {
        let e: Self = serde_json::from_str(text)?;
        e.validate()?;
        Ok(e)
    }

    /// Check the content: version, a positive step, at least one frame, finite numbers,
    /// non-decreasing times, non-negative thrusts.
    ///
    /// # Errors
    /// The first problem found.
    pub fn validate(&self) -> Result<(), ReplayError> {
        if self.version != FORMAT_VERSION {
            return Err(ReplayError::Version { found: self.version });
        }
        let bad = |m: String| Err(ReplayError::Invalid(m));
        if !(self.dt_s.is_finite() && self.dt_s > 0.0) {
            return bad(format!("dt_s = {}", self.dt_s));
        }
        let g = &self.geometry;
        let dims = [
            g.width_m,
            g.height_m,
            g.deck_width_m,
            g.body_m[0],
            g.body_m[1],
            g.leg_m[0],
            g.leg_m[1],
            g.nozzle_m[0],
            g.nozzle_m[1],
            g.main_full_n,
        ];
        if dims.iter().any(|v| !(v.is_finite() && *v > 0.0))
            || ![g.sea_level_m, g.hull_height_m, g.pad_fraction, g.side_thruster_height_m, g.side_full_n]
                .iter()
                .all(|v| v.is_finite())
        {
            return bad("geometry has a non-finite or non-positive size".into());
        }
        if self.frames.is_empty() {
            return bad("no frames".into());
        }
        let mut prev = f64::NEG_INFINITY;
        for (i, f) in self.frames.iter().enumerate() {
            let poses = [f.body, f.legs[0], f.legs[1], f.nozzle, f.barge];
            let finite = poses.iter().all(|p| p.x.is_finite() && p.z.is_finite() && p.angle.is_finite())
                && f.t.is_finite()
                && f.main_n.is_finite()
                && f.side_n.is_finite()
                && f.fuel_kg.is_finite();
            if !finite {
                return bad(format!("frame {i} has a non-finite value"));
            }
            if f.t < prev {
                return bad(format!("frame {i}: time {} before the previous frame's {prev}", f.t));
            }
            if f.main_n < 0.0 {
                return bad(format!("frame {i}: negative main thrust {}", f.main_n));
            }
            prev = f.t;
        }
        Ok(())
    }
}

/// One self-contained HTML page (no external resources) animating `e`: canvas drawing of sea,
/// barge with pad flags, body, legs, nozzle, main plume (length ∝ main thrust) and side plume
/// (∝ side thrust); play/pause, a time slider, the time, fuel and contacts; a telemetry strip
/// (altitude, speeds, tilt, throttle, gimbal and fuel against time, with a cursor at the frame
/// shown); a frame counter (`#drawn`, frames drawn so far) and an error box (`#errors`, empty
/// unless a script error or `console.error` happened) for automated checks.
pub fn to_html(e: &Episode) -> String {
    let title = if e.label.is_empty() { "rocket landing replay" } else { &e.label };
    render(title, &[("", e)])
}

/// One page holding several runs of the same case (e.g. one per controller), with a selector
/// to switch between them; the page's address fragment (`case-01.html#mpc`) picks the run
/// shown first. Otherwise as [`to_html`].
pub fn to_html_runs(runs: &[(&str, &Episode)]) -> String {
    if let [(_, e)] = runs {
        return to_html(e);
    }
    let names: Vec<&str> = runs.iter().map(|(n, _)| *n).collect();
    render(&format!("rocket landing replay: {}", names.join(", ")), runs)
}

/// The page template (minijinja), embedded.
const TEMPLATE: &str = include_str!("templates/replay.html");

#[derive(Serialize)]
struct RunJson<'a> {
    name: &'a str,
    episode: &'a Episode,
}

fn render(title: &str, runs: &[(&str, &Episode)]) -> String {
    let data: Vec<RunJson<'_>> = runs.iter().map(|(name, episode)| RunJson { name, episode }).collect();
    // Safe inside <script type="application/json">: no "</" can close the element.
    let json = serde_json::to_string(&data).unwrap_or_default().replace("</", "<\\/");
    let names: Vec<minijinja::Value> = runs.iter().map(|(n, _)| minijinja::context! { name => *n }).collect();
    let mut env = minijinja::Environment::new();
    // The template is ours and fixed: failing to parse or render it is a build defect.
    env.add_template("replay.html", TEMPLATE).expect("replay template parses");
    env.get_template("replay.html")
        .and_then(|t| t.render(minijinja::context! { title => title, runs => names, runs_json => json }))
        .expect("replay template renders")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Preset, VehicleParams, WorldParams};
    use crate::world::Actuation;

    fn episode() -> Episode {
        let mut w =
            RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), Preset::Thesis, 16.5, 20.0)
                .unwrap();
        let mut e = Episode::new(&w);
        for k in 0..30 {
            w.step(&Actuation { main: 0.7, side: 0.8, nozzle_rad: 0.005 * k as f64, ..Actuation::off() });
            e.record(&w);
        }
        e
    }

    #[test]
    fn json_round_trip_and_validation() {
        let mut e = episode();
        e.label = "a </script> label".into();
        let back = Episode::from_json(&e.to_json()).unwrap();
        assert_eq!(back, e);
        assert!(back.frames[5].main_n > 0.0 && back.frames[5].side_n > 0.0);
        let mut bad = e.clone();
        bad.frames[3].body.x = f64::NAN;
        assert!(bad.validate().is_err());
        let mut bad = e.clone();
        bad.frames[4].t = -1.0;
        assert!(matches!(bad.validate(), Err(ReplayError::Invalid(_))));
        let mut bad = e.clone();
        bad.version = 7;
        assert!(matches!(Episode::from_json(&bad.to_json()), Err(ReplayError::Version { found: 7 })));
        assert!(matches!(Episode::from_json("{\"version\": 1}"), Err(ReplayError::Parse(_))));
        let mut bad = e;
        bad.frames.clear();
        assert!(bad.validate().is_err());
    }

    #[test]
    fn html_is_self_contained_and_escaped() {
        let mut e = episode();
        e.label = "case </script><b>".into();
        let html = to_html(&e);
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("src="));
        // Exactly the two script elements of the template close.
        assert_eq!(html.matches("</script>").count(), 2);
        assert!(html.contains("case &lt;&#x2f;script&gt;&lt;b&gt;"), "title escaped");
        assert!(!html.contains("<select"), "one run: no selector");
        assert!(html.contains("id=\"strip\""), "telemetry strip");
        let back = embedded(&html);
        assert_eq!(back.len(), 1);
        // "<\/" is a valid JSON escape of "</": the embedded text parses as it is.
        assert_eq!(back[0].1, e);
    }

    /// The runs embedded in a page: (name, episode).
    fn embedded(html: &str) -> Vec<(String, Episode)> {
        let start = html.find("id=\"episodes\">").unwrap() + "id=\"episodes\">".len();
        let end = start + html[start..].find("</script>").unwrap();
        let v: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
        v.as_array()
            .unwrap()
            .iter()
            .map(|r| {
                let ep = serde_json::from_value(r["episode"].clone()).unwrap();
                (r["name"].as_str().unwrap().to_string(), ep)
            })
            .collect()
    }

    #[test]
    fn several_runs_get_a_selector_in_their_order() {
        let a = episode();
        let mut b = episode();
        b.label = "b".into();
        let html = to_html_runs(&[("pid", &a), ("mpc <x>", &b)]);
        assert!(html.contains("<select id=\"run\">"));
        assert!(html.contains(">pid</option>") && html.contains(">mpc &lt;x&gt;</option>"));
        let back = embedded(&html);
        assert_eq!(back, vec![("pid".to_string(), a.clone()), ("mpc <x>".to_string(), b)]);
        // One run is the single-run page.
        assert_eq!(to_html_runs(&[("pid", &a)]), to_html(&a));
    }
}
