//! The scene as RGB frames, drawn on the CPU with tiny-skia: sea, barge with its pad markers,
//! legs (green while in contact), body, nozzle, the main plume (3 m at full thrust) and the side
//! thruster's puff, as the replay page draws them. Used by the Python environment's
//! `render_mode="rgb_array"` (and so by Gymnasium's video recorder).
//!
//! The view holds the world's width and 1.2 × its height (sky above the start), fitted into
//! the frame with the aspect kept and centred; pixels outside it are sky.
//!
//! ```
//! use gnc_rocket::prelude::*;
//! use gnc_rocket::render::Renderer;
//! use gnc_rocket::replay::{Frame, Geometry};
//! let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
//! env.reset(Some(1), None).unwrap();
//! let w = env.world();
//! let mut r = Renderer::new(120, 80, &Geometry::of(w)).unwrap();
//! let rgb = r.draw_rgb(&Frame::of(w, 0.0, 0.0));
//! assert_eq!(rgb.len(), 120 * 80 * 3);
//! ```

use crate::replay::{Frame, Geometry};
use crate::world::Pose2d;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Transform};

/// Largest frame side, pixels.
pub const MAX_SIDE_PX: u32 = 4096;

const SKY: [u8; 3] = [0xcf, 0xe3, 0xf5];
const SEA: [u8; 3] = [0x1f, 0x5f, 0xa8];
const HULL: [u8; 3] = [0x44, 0x44, 0x44];
const MARKER: [u8; 3] = [0xdd, 0xdd, 0xdd];
const FLAG: [u8; 3] = [0xe0, 0xb0, 0x00];
const NOZZLE: [u8; 3] = [0x33, 0x33, 0x33];
const LEG: [u8; 3] = [0x55, 0x55, 0x55];
const LEG_DOWN: [u8; 3] = [0x22, 0xaa, 0x22];
const BODY: [u8; 3] = [0xee, 0xee, 0xee];
const PLUME: [u8; 4] = [0xff, 0x8c, 0x00, 0xd9];
const PUFF: [u8; 4] = [0xe6, 0xe6, 0xff, 0xe6];

/// Draws frames of one scene geometry at one size.
pub struct Renderer {
    pixmap: Pixmap,
    g: Geometry,
    /// World metres to pixels.
    view: Transform,
}

impl Renderer {
    /// A renderer of `width` × `height` pixels for scenes of geometry `g`.
    ///
    /// # Errors
    /// A side of 0 or above [`MAX_SIDE_PX`], or a geometry with a non-positive world size.
    pub fn new(width: u32, height: u32, g: &Geometry) -> Result<Self, String> {
        if !(1..=MAX_SIDE_PX).contains(&width) || !(1..=MAX_SIDE_PX).contains(&height) {
            return Err(format!(
                "render size {width}×{height}: each side must be in 1..={MAX_SIDE_PX} pixels"
            ));
        }
        if !(g.width_m > 0.0 && g.height_m > 0.0) {
            return Err(format!("scene of {} × {} m: expected a positive size", g.width_m, g.height_m));
        }
        let pixmap = Pixmap::new(width, height)
            .ok_or_else(|| format!("render size {width}×{height}: cannot allocate"))?;
        let (w, h) = (f64::from(width), f64::from(height));
        let scale = (w / g.width_m).min(h / (1.2 * g.height_m));
        let x0 = 0.5 * (w - scale * g.width_m);
        let bottom = 0.5 * (h + scale * 1.2 * g.height_m);
        // x right, z up, metres → pixels with y down.
        let view = Transform::from_row(scale as f32, 0.0, 0.0, -scale as f32, x0 as f32, bottom as f32);
        Ok(Self { pixmap, g: g.clone(), view })
    }

    /// The frame size, pixels (width, height).
    pub fn size(&self) -> (u32, u32) {
        (self.pixmap.width(), self.pixmap.height())
    }

    fn rect(&mut self, t: Transform, x0: f64, z0: f64, w: f64, h: f64, rgba: [u8; 4]) {
        if let Some(r) = Rect::from_xywh(x0 as f32, z0 as f32, w as f32, h as f32) {
            let mut p = Paint::default();
            p.set_color_rgba8(rgba[0], rgba[1], rgba[2], rgba[3]);
            p.anti_alias = true;
            self.pixmap.fill_rect(r, &p, t, None);
        }
    }

    fn triangle(&mut self, t: Transform, pts: [[f64; 2]; 3], rgba: [u8; 4]) {
        let mut b = PathBuilder::new();
        b.move_to(pts[0][0] as f32, pts[0][1] as f32);
        b.line_to(pts[1][0] as f32, pts[1][1] as f32);
        b.line_to(pts[2][0] as f32, pts[2][1] as f32);
        b.close();
        if let Some(path) = b.finish() {
            let mut p = Paint::default();
            p.set_color_rgba8(rgba[0], rgba[1], rgba[2], rgba[3]);
            p.anti_alias = true;
            self.pixmap.fill_path(&path, &p, FillRule::Winding, t, None);
        }
    }

    fn at(&self, p: &Pose2d) -> Transform {
        self.view.pre_translate(p.x as f32, p.z as f32).pre_rotate(p.angle.to_degrees() as f32)
    }

    /// Draw `f`; the pixels are the pixmap's premultiplied RGBA (opaque, so plain RGBA).
    pub fn draw(&mut self, f: &Frame) -> &[u8] {
        let g = self.g.clone();
        let opaque = |c: [u8; 3]| [c[0], c[1], c[2], 0xff];
        self.pixmap.fill(Color::from_rgba8(SKY[0], SKY[1], SKY[2], 0xff));
        self.rect(self.view, -g.width_m, -10.0, 3.0 * g.width_m, g.sea_level_m + 10.0, opaque(SEA));
        let t = self.at(&f.barge);
        self.rect(t, -0.5 * g.deck_width_m, -g.hull_height_m, g.deck_width_m, g.hull_height_m, opaque(HULL));
        let pad = 0.5 * g.pad_fraction * g.deck_width_m;
        for s in [-1.0, 1.0] {
            self.rect(t, s * pad - 0.05, 0.0, 0.1, 1.2, opaque(MARKER));
            self.triangle(t, [[s * pad, 1.2], [s * pad + 0.6, 1.0], [s * pad, 0.8]], opaque(FLAG));
        }
        let t = self.at(&f.nozzle);
        let plume = 3.0 * f.main_n / g.main_full_n;
        let half_nozzle = 0.5 * g.nozzle_m[0];
        if plume > 0.0 {
            self.triangle(t, [[-half_nozzle, 0.0], [half_nozzle, 0.0], [0.0, -plume]], PLUME);
        }
        self.rect(t, -half_nozzle, 0.0, g.nozzle_m[0], g.nozzle_m[1], opaque(NOZZLE));
        for (k, leg) in f.legs.iter().enumerate() {
            let down = if k == 0 { f.contacts.left_leg } else { f.contacts.right_leg };
            let t = self.at(leg);
            self.rect(
                t,
                -0.5 * g.leg_m[0],
                -0.5 * g.leg_m[1],
                g.leg_m[0],
                g.leg_m[1],
                opaque(if down { LEG_DOWN } else { LEG }),
            );
        }
        let t = self.at(&f.body);
        self.rect(t, -0.5 * g.body_m[0], 0.0, g.body_m[0], g.body_m[1], opaque(BODY));
        if f.side_n != 0.0 {
            let s = f.side_n.signum();
            let len = 1.5 * f.side_n.abs() / g.side_full_n;
            let (x0, zt) = (-s * 0.5 * g.body_m[0], g.side_thruster_height_m);
            self.triangle(t, [[x0, zt - 0.1], [x0, zt + 0.1], [x0 - s * len, zt]], PUFF);
        }
        self.pixmap.data()
    }

    /// Draw `f` as packed RGB, row-major from the top-left (`height × width × 3` bytes).
    pub fn draw_rgb(&mut self, f: &Frame) -> Vec<u8> {
        self.draw(f).chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Env, EnvConfig, RocketEnv};

    fn pixel(rgb: &[u8], w: u32, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y * w + x) as usize;
        [rgb[i], rgb[i + 1], rgb[i + 2]]
    }

    #[test]
    fn the_scene_is_where_the_world_puts_it() {
        let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
        env.reset(Some(0), None).unwrap();
        let w = env.world();
        let g = Geometry::of(w);
        let (wpx, hpx) = (300, 200);
        let mut r = Renderer::new(wpx, hpx, &g).unwrap();
        let f = Frame::of(w, 0.0, 0.0);
        let rgb = r.draw_rgb(&f);
        assert_eq!(rgb.len(), (wpx * hpx * 3) as usize);
        // The same transform as the renderer's, computed here from its definition.
        let scale = (f64::from(wpx) / g.width_m).min(f64::from(hpx) / (1.2 * g.height_m));
        let x0 = 0.5 * (f64::from(wpx) - scale * g.width_m);
        let bottom = 0.5 * (f64::from(hpx) + scale * 1.2 * g.height_m);
        let px = |x: f64, z: f64| ((x0 + scale * x) as u32, (bottom - scale * z) as u32);
        // The top row is sky, a point just above the bottom is sea.
        assert_eq!(pixel(&rgb, wpx, 1, 0), SKY);
        let (sx, sy) = px(1.0, 0.5 * g.sea_level_m);
        assert_eq!(pixel(&rgb, wpx, sx, sy), SEA);
        // The hull under the deck centre, and the body a little above its origin.
        let (hx, hy) = px(f.barge.x, f.barge.z - 0.5 * g.hull_height_m);
        assert_eq!(pixel(&rgb, wpx, hx, hy), HULL);
        let (a, up) = (f.body.angle, 0.5 * g.body_m[1]);
        let (bx, by) = px(f.body.x - up * a.sin(), f.body.z + up * a.cos());
        assert_eq!(pixel(&rgb, wpx, bx, by), BODY);
    }

    #[test]
    fn the_plume_shows_only_with_thrust_and_sizes_are_checked() {
        let mut env = RocketEnv::new(EnvConfig::default()).unwrap();
        env.reset(Some(0), None).unwrap();
        let w = env.world();
        let g = Geometry::of(w);
        let (wpx, hpx) = (600, 400);
        let mut r = Renderer::new(wpx, hpx, &g).unwrap();
        let off = r.draw_rgb(&Frame::of(w, 0.0, 0.0));
        let on = r.draw_rgb(&Frame::of(w, g.main_full_n, 0.0));
        // The plume's colour over the sky (85 % opaque), with a margin for anti-aliased edges.
        let orange = |v: &[u8]| {
            v.chunks_exact(3).filter(|p| p[0] > 200 && p[1] > 100 && p[1] < 170 && p[2] < 80).count()
        };
        assert_eq!(orange(&off), 0);
        // At full thrust the plume is a triangle of the nozzle's width and 3 m: its area in
        // pixels, less the edge pixels (a perimeter of about 6 m, one pixel wide) is the floor.
        let scale = (f64::from(wpx) / g.width_m).min(f64::from(hpx) / (1.2 * g.height_m));
        let area = 0.5 * g.nozzle_m[0] * 3.0 * scale * scale;
        let floor = (area - 6.0 * scale).max(1.0);
        assert!(orange(&on) as f64 >= floor, "{} plume pixels, area {area:.0}", orange(&on));
        assert!(Renderer::new(0, 10, &g).is_err() && Renderer::new(10, MAX_SIDE_PX + 1, &g).is_err());
    }
}
