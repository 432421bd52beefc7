//! Episode replay: record the poses of every part, the thrusts and the barge each step, save as
//! JSON, and render one self-contained HTML page that animates it on a canvas (plume length
//! proportional to thrust) with play/pause and a time slider.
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

/// Escape text for an HTML text node.
fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// One self-contained HTML page (no external resources) animating `e`: canvas drawing of sea,
/// barge with pad flags, body, legs, nozzle, main plume (length ∝ main thrust) and side plume
/// (∝ side thrust); play/pause, a time slider, the time, fuel and contacts; a frame counter
/// (`#drawn`, frames drawn so far) and an error box (`#errors`, empty unless a script error or
/// `console.error` happened) for automated checks.
pub fn to_html(e: &Episode) -> String {
    // Safe inside <script type="application/json">: no "</" can close the element.
    let json = e.to_json().replace("</", "<\\/");
    let title = escape_html(if e.label.is_empty() { "rocket landing replay" } else { &e.label });
    HTML_TEMPLATE.replace("{{TITLE}}", &title).replace("{{EPISODE}}", &json)
}

const HTML_TEMPLATE: &str = r##"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{{TITLE}}</title>
<style>
 body { font-family: sans-serif; margin: 12px; background: #f4f4f4; color: #222; }
 canvas { background: #cfe8ff; border: 1px solid #888; display: block; max-width: 100%; }
 #controls { margin: 8px 0; display: flex; gap: 12px; align-items: center; }
 #slider { flex: 1; }
 #errors { color: #b00; white-space: pre-wrap; }
 .mono { font-family: monospace; }
</style>
</head>
<body>
<h3>{{TITLE}}</h3>
<canvas id="view" width="990" height="780"></canvas>
<div id="controls">
 <button id="play" type="button">Pause</button>
 <input id="slider" type="range" min="0" max="0" value="0" step="1">
 <span class="mono">t = <span id="time">0.00</span> s</span>
</div>
<div class="mono">frame <span id="frame">0</span> / <span id="frames">0</span>; drawn <span id="drawn">0</span>;
 main <span id="main">0</span> N; side <span id="side">0</span> N; fuel <span id="fuel">0</span> kg;
 legs <span id="legs">--</span></div>
<pre id="errors"></pre>
<script type="application/json" id="episode">{{EPISODE}}</script>
<script>
"use strict";
(function () {
  const errBox = document.getElementById("errors");
  function report(msg) { errBox.textContent += msg + "\n"; }
  window.addEventListener("error", function (ev) { report("error: " + ev.message); });
  const origError = console.error.bind(console);
  console.error = function () { report("console.error: " + Array.from(arguments).join(" ")); origError.apply(null, arguments); };

  const ep = JSON.parse(document.getElementById("episode").textContent);
  const g = ep.geometry;
  const frames = ep.frames;
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  // The world (and 20 % of sky above it) fills the canvas.
  const scale = Math.min(1000 / g.width_m, 800 / (g.height_m * 1.2));
  canvas.width = Math.round(g.width_m * scale);
  canvas.height = Math.round(g.height_m * 1.2 * scale);
  const slider = document.getElementById("slider");
  const playBtn = document.getElementById("play");
  slider.max = String(frames.length - 1);
  document.getElementById("frames").textContent = String(frames.length);
  let index = 0, playing = true, drawn = 0;

  // World (x right, z up, metres) to canvas pixels.
  function toCanvas() { ctx.setTransform(scale, 0, 0, -scale, 0, canvas.height); }
  function withPose(p, fn) { ctx.save(); ctx.translate(p.x, p.z); ctx.rotate(p.angle); fn(); ctx.restore(); }
  function rect(x0, z0, w, h, fill) { ctx.fillStyle = fill; ctx.fillRect(x0, z0, w, h); }

  function draw(i) {
    const f = frames[i];
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    toCanvas();
    rect(-g.width_m, -10, 3 * g.width_m, g.sea_level_m + 10, "#1f5fa8");
    withPose(f.barge, function () {
      rect(-g.deck_width_m / 2, -g.hull_height_m, g.deck_width_m, g.hull_height_m, "#444");
      const pad = g.pad_fraction * g.deck_width_m / 2;
      for (const s of [-1, 1]) {
        rect(s * pad - 0.05, 0, 0.1, 1.2, "#ddd");
        ctx.fillStyle = "#e0b000";
        ctx.beginPath(); ctx.moveTo(s * pad, 1.2); ctx.lineTo(s * pad + 0.6, 1.0); ctx.lineTo(s * pad, 0.8); ctx.fill();
      }
    });
    // Main plume from the nozzle's base (its origin), length proportional to thrust (3 m at
    // full thrust).
    const plume = 3.0 * f.main_n / g.main_full_n;
    withPose(f.nozzle, function () {
      if (plume > 0) {
        ctx.fillStyle = "rgba(255,140,0,0.85)";
        ctx.beginPath();
        ctx.moveTo(-g.nozzle_m[0] / 2, 0);
        ctx.lineTo(g.nozzle_m[0] / 2, 0);
        ctx.lineTo(0, -plume);
        ctx.fill();
      }
      rect(-g.nozzle_m[0] / 2, 0, g.nozzle_m[0], g.nozzle_m[1], "#333");
    });
    for (let k = 0; k < 2; k++) {
      const c = k === 0 ? f.contacts.left_leg : f.contacts.right_leg;
      withPose(f.legs[k], function () {
        rect(-g.leg_m[0] / 2, -g.leg_m[1] / 2, g.leg_m[0], g.leg_m[1], c ? "#2a2" : "#555");
      });
    }
    withPose(f.body, function () {
      rect(-g.body_m[0] / 2, 0, g.body_m[0], g.body_m[1], "#eee");
      ctx.strokeStyle = "#222"; ctx.lineWidth = 0.03;
      ctx.strokeRect(-g.body_m[0] / 2, 0, g.body_m[0], g.body_m[1]);
      // Side plume: the gas leaves opposite to the push, length proportional to |F_S| (1.5 m full).
      if (f.side_n !== 0) {
        const s = Math.sign(f.side_n), len = 1.5 * Math.abs(f.side_n) / g.side_full_n;
        const x0 = -s * g.body_m[0] / 2;
        ctx.fillStyle = "rgba(230,230,255,0.9)";
        ctx.beginPath();
        ctx.moveTo(x0, g.side_thruster_height_m - 0.1);
        ctx.lineTo(x0, g.side_thruster_height_m + 0.1);
        ctx.lineTo(x0 - s * len, g.side_thruster_height_m);
        ctx.fill();
      }
    });
    document.getElementById("time").textContent = f.t.toFixed(2);
    document.getElementById("frame").textContent = String(i);
    document.getElementById("main").textContent = f.main_n.toFixed(0);
    document.getElementById("side").textContent = f.side_n.toFixed(1);
    document.getElementById("fuel").textContent = f.fuel_kg.toFixed(2);
    document.getElementById("legs").textContent =
      (f.contacts.left_leg ? "L" : "-") + (f.contacts.right_leg ? "R" : "-");
    slider.value = String(i);
    drawn += 1;
    document.getElementById("drawn").textContent = String(drawn);
  }

  playBtn.addEventListener("click", function () {
    playing = !playing;
    if (playing && index >= frames.length - 1) { index = 0; }
    playBtn.textContent = playing ? "Pause" : "Play";
  });
  slider.addEventListener("input", function () { index = Number(slider.value); draw(index); });
  function tick() {
    if (playing) {
      draw(index);
      if (index < frames.length - 1) { index += 1; } else { playing = false; playBtn.textContent = "Play"; }
    }
    setTimeout(tick, 1000 * ep.dt_s);
  }
  draw(0);
  tick();
})();
</script>
</body>
</html>
"##;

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
        assert!(html.contains("case &lt;/script&gt;&lt;b&gt;"));
        let start = html.find("id=\"episode\">").unwrap() + "id=\"episode\">".len();
        let end = start + html[start..].find("</script>").unwrap();
        // "<\/" is a valid JSON escape of "</": the embedded text parses as it is.
        let back: Episode = serde_json::from_str(&html[start..end]).unwrap();
        assert_eq!(back, e);
    }
}
