//! `ivntr plan --render DIR`: a top view of each state of an executed plan as SVG.
//!
//! The view is generic over specs: every object with a pose feature is drawn at its first pose,
//! with its x-axis as a heading line and its name and height as a label. What else is drawn
//! the spec declares in its `render` block ([`ivntr_compiler::ir::RenderHints`]), never guessed
//! from names: the legged robot's type (its 0.85 × 0.25 m footprint at the body, its second
//! pose as the hand, joined to the body), the platforms' type and side, the features that mark
//! an object done (filled) or held (dashed), and the constants that are allowed regions. A spec
//! whose objects are point clouds (Engrave's blocks) asks for a side view instead (`side`):
//! each object's cloud seen along y, so piles, a block turned over and its relief (a bump or a
//! dent sticking out of a face) show as the points do.

use crate::fail::{Failure, write_atomic};
use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::step;
use ivntr_compiler::state::{State, Task};
use ivntr_compiler::types::FeatureKind;
use ivntr_planner::refine::Action;
use std::fmt::Write;
use std::path::Path;

/// Pixels per metre.
const SCALE: f64 = 80.0;
/// The robot footprint (length, width) in metres, as in the reference.
const FOOTPRINT: (f64, f64) = (0.85, 0.25);

/// A planar pose read from a state: x, y, yaw, and z when the pose is 3-D.
#[derive(Clone, Copy)]
struct Planar {
    x: f64,
    y: f64,
    yaw: f64,
    z: Option<f64>,
}

fn planar(kind: FeatureKind, f: &[f64]) -> Option<Planar> {
    match kind {
        FeatureKind::Pose2 => Some(Planar {
            x: f[0],
            y: f[1],
            yaw: f[2],
            z: None,
        }),
        FeatureKind::Pose3 => {
            let (w, i, j, k) = (f[3], f[4], f[5], f[6]);
            Some(Planar {
                x: f[0],
                y: f[1],
                yaw: (2.0 * (w * k + i * j)).atan2(1.0 - 2.0 * (j * j + k * k)),
                z: Some(f[2]),
            })
        }
        _ => None,
    }
}

/// How an object is drawn: platforms first, so robots standing on them stay visible.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Platform,
    Object,
    Robot,
}

/// One object's drawable facts.
struct Drawn {
    name: String,
    kind: Kind,
    pose: Planar,
    hand: Option<Planar>,
    done: bool,
    held: bool,
}

fn objects(domain: &Domain, state: &State) -> Vec<Drawn> {
    let o = &state.objects;
    let hints = &domain.render;
    (0..o.names.len())
        .filter_map(|i| {
            let t = o.types[i];
            let ty = &domain.types[t];
            let flag = |names: &[String]| {
                names.iter().any(|n| {
                    ty.feature(n)
                        .is_some_and(|f| state.data[o.offsets[i] + f.offset] > 0.5)
                })
            };
            let mut poses = ty.features.iter().filter_map(|f| {
                let s = o.offsets[i] + f.offset;
                planar(f.kind, &state.data[s..s + f.kind.width()])
            });
            let pose = poses.next()?;
            let (kind, hand) = if hints.legged == Some(t) {
                (Kind::Robot, poses.next())
            } else if hints.platform == Some(t) {
                (Kind::Platform, None)
            } else {
                (Kind::Object, None)
            };
            Some(Drawn {
                name: o.names[i].clone(),
                kind,
                pose,
                hand,
                done: flag(&hints.done),
                held: flag(&hints.held),
            })
        })
        .collect()
}

/// An SVG of `w` × `h` pixels, white, with room for a caption line below.
fn svg_open(w: f64, h: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" font-family="sans-serif" font-size="11">"#,
        w,
        h + 24.0
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    s
}

/// Ends [`svg_open`]'s SVG with `caption` under a drawing `h` pixels high.
fn svg_close(mut s: String, h: f64, caption: &str) -> String {
    let _ = writeln!(
        s,
        r#"<text x="8" y="{:.0}">{}</text>"#,
        h + 16.0,
        caption.replace('&', "&amp;").replace('<', "&lt;")
    );
    s.push_str("</svg>\n");
    s
}

/// Pixels per metre of the side view: its objects are small (Engrave's cubes are 0.1 m).
const SIDE_SCALE: f64 = 500.0;

/// The side view of one state: every object of type `ty` as the points of its first cloud,
/// x to the right and z up, labelled with its name; `done` objects in green.
fn side_svg(domain: &Domain, state: &State, ty: usize, caption: &str) -> String {
    let o = &state.objects;
    let Some(cloud) = domain.types[ty]
        .features
        .iter()
        .find(|f| matches!(f.kind, FeatureKind::Cloud(_)))
    else {
        return String::new(); // the compiler checked that the type has one
    };
    let done = |i: usize| {
        domain.render.done.iter().any(|n| {
            domain.types[ty]
                .feature(n)
                .is_some_and(|f| state.data[o.offsets[i] + f.offset] > 0.5)
        })
    };
    let clouds: Vec<(usize, &[f64])> = o.by_type[ty]
        .iter()
        .map(|&i| {
            let s = o.offsets[i as usize] + cloud.offset;
            (i as usize, &state.data[s..s + cloud.kind.width()])
        })
        .collect();
    let (mut lo, mut hi) = ([0.0f64, 0.0], [0.0f64, 0.0]);
    for p in clouds.iter().flat_map(|(_, c)| c.chunks_exact(3)) {
        lo = [lo[0].min(p[0]), lo[1].min(p[2])];
        hi = [hi[0].max(p[0]), hi[1].max(p[2])];
    }
    let pad = 0.1;
    let (w, h) = (
        (hi[0] - lo[0] + 2.0 * pad) * SIDE_SCALE,
        (hi[1] - lo[1] + 2.0 * pad) * SIDE_SCALE,
    );
    let px = |x: f64| (x - lo[0] + pad) * SIDE_SCALE;
    let pz = |z: f64| (hi[1] + pad - z) * SIDE_SCALE;
    let mut s = svg_open(w, h);
    // The ground, z = 0.
    let _ = writeln!(
        s,
        r##"<line x1="0" y1="{0:.1}" x2="{w:.0}" y2="{0:.1}" stroke="#999" stroke-width="1"/>"##,
        pz(0.0)
    );
    for (i, c) in &clouds {
        // One path per object, a 1.5-pixel square per point, keeps a 1024-point cloud small.
        let mut d = String::new();
        for p in c.chunks_exact(3) {
            let _ = write!(d, "M{:.1} {:.1}h1.5v1.5h-1.5z", px(p[0]), pz(p[2]));
        }
        let fill = if done(*i) { "#2a2" } else { "#335" };
        let _ = writeln!(s, r#"<path d="{d}" fill="{fill}"/>"#);
        let (mut cx, mut top) = (0.0, f64::NEG_INFINITY);
        for p in c.chunks_exact(3) {
            cx += p[0] / (c.len() / 3) as f64;
            top = top.max(p[2]);
        }
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            px(cx),
            pz(top) - 4.0,
            o.names[*i]
        );
    }
    svg_close(s, h, caption)
}

/// The SVG of one state, with `caption` under the drawing.
pub fn svg(domain: &Domain, state: &State, caption: &str) -> String {
    svg_tracks(domain, state, caption, &[])
}

/// A commanded body position and the one observed after it, `[x, y]` each.
pub type TrackXy = ([f64; 2], [f64; 2]);

/// The top view of `state` with the robot's walks over it: each commanded body position (a
/// blue cross) joined to where the robot was observed afterwards (an orange dot), and the
/// observed path. Side views ignore the tracks.
pub fn svg_tracks(domain: &Domain, state: &State, caption: &str, tracks: &[TrackXy]) -> String {
    if let Some(ty) = domain.render.side {
        return side_svg(domain, state, ty, caption);
    }
    let regions = &domain.render.regions;
    let drawn = objects(domain, state);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let pts = regions
        .iter()
        .flatten()
        .copied()
        .chain(drawn.iter().map(|d| [d.pose.x, d.pose.y]))
        .chain(tracks.iter().flat_map(|(c, o)| [*c, *o]));
    for p in pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if !lo[0].is_finite() {
        (lo, hi) = ([0.0, 0.0], [1.0, 1.0]);
    }
    let pad = 0.8;
    let (w, h) = (
        (hi[0] - lo[0] + 2.0 * pad) * SCALE,
        (hi[1] - lo[1] + 2.0 * pad) * SCALE,
    );
    // World y grows up, SVG y grows down.
    let px = |x: f64| (x - lo[0] + pad) * SCALE;
    let py = |y: f64| (hi[1] + pad - y) * SCALE;
    let mut s = svg_open(w, h);
    for r in regions {
        let p: Vec<String> = r
            .iter()
            .map(|q| format!("{:.1},{:.1}", px(q[0]), py(q[1])))
            .collect();
        let _ = writeln!(
            s,
            r##"<polygon points="{}" fill="#eef5ea" stroke="#8a8" stroke-width="1"/>"##,
            p.join(" ")
        );
    }
    let rotated_rect = |s: &mut String, c: Planar, len: f64, wid: f64, style: &str| {
        let (cs, sn) = (c.yaw.cos(), c.yaw.sin());
        let corners: Vec<String> = [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)]
            .iter()
            .map(|(a, b)| {
                let (dx, dy) = (a * len / 2.0, b * wid / 2.0);
                format!(
                    "{:.1},{:.1}",
                    px(c.x + dx * cs - dy * sn),
                    py(c.y + dx * sn + dy * cs)
                )
            })
            .collect();
        let _ = writeln!(s, r#"<polygon points="{}" {style}/>"#, corners.join(" "));
    };
    let heading = |s: &mut String, c: Planar, len: f64, color: &str| {
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{color}" stroke-width="2"/>"#,
            px(c.x),
            py(c.y),
            px(c.x + len * c.yaw.cos()),
            py(c.y + len * c.yaw.sin())
        );
    };
    let side = domain.render.platform_size;
    let mut order: Vec<&Drawn> = drawn.iter().collect();
    order.sort_by_key(|d| d.kind);
    for d in order {
        let dash = if d.held {
            r#" stroke-dasharray="4 3""#
        } else {
            ""
        };
        match d.kind {
            Kind::Robot => {
                rotated_rect(
                    &mut s,
                    d.pose,
                    FOOTPRINT.0,
                    FOOTPRINT.1,
                    r##"fill="#fde7b0" stroke="#b07a00" stroke-width="1.5""##,
                );
                heading(&mut s, d.pose, 0.5, "#b07a00");
                if let Some(hd) = d.hand {
                    let _ = writeln!(
                        s,
                        r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#777" stroke-dasharray="3 2"/><circle cx="{:.1}" cy="{:.1}" r="4" fill="#444"/>"##,
                        px(d.pose.x),
                        py(d.pose.y),
                        px(hd.x),
                        py(hd.y),
                        px(hd.x),
                        py(hd.y)
                    );
                    heading(&mut s, hd, 0.25, "#444");
                }
            }
            Kind::Platform => rotated_rect(
                &mut s,
                d.pose,
                side,
                side,
                &format!(r##"fill="#d9d9e8" stroke="#557" stroke-width="1.5"{dash}"##),
            ),
            Kind::Object => {
                let fill = if d.done { "#5b5" } else { "white" };
                let _ = writeln!(
                    s,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="7" fill="{fill}" stroke="#c33" stroke-width="2"{dash}/>"##,
                    px(d.pose.x),
                    py(d.pose.y)
                );
                heading(&mut s, d.pose, 0.35, "#c33");
            }
        }
        let z = d.pose.z.map(|z| format!(" z={z:.2}")).unwrap_or_default();
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{}{z}</text>"#,
            px(d.pose.x) + 9.0,
            py(d.pose.y) - 9.0,
            d.name
        );
    }
    if tracks.len() > 1 {
        let path: Vec<String> = tracks
            .iter()
            .map(|(_, o)| format!("{:.1},{:.1}", px(o[0]), py(o[1])))
            .collect();
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#e08a00" stroke-width="1" stroke-opacity="0.6"/>"##,
            path.join(" ")
        );
    }
    for (c, o) in tracks {
        let (cx, cy) = (px(c[0]), py(c[1]));
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#1f5fbf" stroke-width="1.5"/><line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#1f5fbf" stroke-width="1.5"/><line x1="{cx:.1}" y1="{cy:.1}" x2="{:.1}" y2="{:.1}" stroke="#555" stroke-width="1"/><circle cx="{:.1}" cy="{:.1}" r="3" fill="#e08a00"/>"##,
            cx - 5.0,
            cy - 5.0,
            cx + 5.0,
            cy + 5.0,
            cx - 5.0,
            cy + 5.0,
            cx + 5.0,
            cy - 5.0,
            px(o[0]),
            py(o[1]),
            px(o[0]),
            py(o[1]),
        );
    }
    svg_close(s, h, caption)
}

/// Writes `DIR/task-III-KK.svg` for the initial state (KK = 00) and the state after each
/// executed step, replaying the plan with the same execution seed as the success check.
pub fn render_plan(
    domain: &Domain,
    dir: &Path,
    index: usize,
    task: &Task,
    actions: &[Action],
    exec_seed: u64,
) -> Result<(), Failure> {
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", dir.display())))?;
    let mut machine = Machine::new(domain);
    let mut rng = ivntr_planner::execute::execution_rng(exec_seed, index as u64);
    let mut state = task.init.clone();
    let names = &task.init.objects.names;
    let write = |k: usize, state: &State, caption: String| {
        let path = dir.join(format!("task-{index:03}-{k:02}.svg"));
        write_atomic(&path, svg(domain, state, &caption).as_bytes())
    };
    write(0, &state, format!("task {index}: initial state"))?;
    for (k, a) in actions.iter().enumerate() {
        let next = step(
            &mut machine,
            &state,
            a.controller,
            &a.objects,
            &a.params,
            &mut rng,
        )
        .map_err(|e| Failure::user(format!("task {index}, step {k}: {e}")))?;
        state = next.state;
        let objs: Vec<&str> = a
            .objects
            .iter()
            .map(|&o| names[o as usize].as_str())
            .collect();
        let caption = format!(
            "task {index}, after step {k}: {}({}){}",
            domain.controllers[a.controller].name,
            objs.join(", "),
            if next.applied { "" } else { " — not applied" }
        );
        write(k + 1, &state, caption)?;
    }
    Ok(())
}
