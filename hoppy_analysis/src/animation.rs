//! A self-contained HTML page that animates the leg in side view (inline JS and data).

use std::fmt::Write as _;

use hoppy_description::{HoppyModel, Q};
use nalgebra::Vector3;

use crate::data::BagData;

/// Knee joint index in the model chain.
const KNEE: usize = 3;

/// One animation frame: hip, knee and toe in side view (travel m, height m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Time, s.
    pub t: f64,
    /// Hip axis (x = arc length travelled, z).
    pub hip: (f64, f64),
    /// Knee.
    pub knee: (f64, f64),
    /// Toe.
    pub toe: (f64, f64),
    /// Toe on the ground.
    pub stance: bool,
}

/// Side-view frames at most every `period_s` seconds.
pub fn frames(data: &BagData, model: &HoppyModel, period_s: f64) -> Vec<Frame> {
    let radius = model.boom_radius();
    let mut out: Vec<Frame> = Vec::new();
    let mut contact_i = 0;
    let mut in_contact = false;
    for (k, &t) in data.joints.t.iter().enumerate() {
        while contact_i < data.contact.len() && data.contact[contact_i].t <= t {
            in_contact = data.contact[contact_i].in_contact;
            contact_i += 1;
        }
        if out.last().is_some_and(|f| t - f.t < period_s) {
            continue;
        }
        let q = data.joints.q[k].map(|v| if v.is_finite() { v } else { 0.0 });
        let qv = Q::new(q[0], q[1], q[2], q[3]);
        let hip = model.hip_position(&qv);
        let knee = model.kinematics(&qv).joint_frame_pose(KNEE).translation;
        let toe = model.toe_position(&qv);
        // Travel direction of the hip for positive yaw.
        let tangent = Vector3::new(-q[0].sin(), q[0].cos(), 0.0);
        let side = |p: Vector3<f64>| (radius * q[0] + (p - hip).dot(&tangent), p.z);
        out.push(Frame {
            t,
            hip: side(hip),
            knee: side(knee),
            toe: side(toe),
            stance: in_contact,
        });
    }
    out
}

fn push_array(out: &mut String, name: &str, values: impl Iterator<Item = f64>) {
    let _ = write!(out, "{name}:[");
    for (i, v) in values.enumerate() {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(
            out,
            "{}",
            if v.is_finite() {
                (v * 1e5).round() / 1e5
            } else {
                0.0
            }
        );
    }
    out.push_str("],\n");
}

/// The HTML page (no external resources).
pub fn animation_html(title: &str, frames: &[Frame]) -> String {
    let mut data = String::from("{\n");
    push_array(&mut data, "t", frames.iter().map(|f| f.t));
    push_array(&mut data, "hx", frames.iter().map(|f| f.hip.0));
    push_array(&mut data, "hz", frames.iter().map(|f| f.hip.1));
    push_array(&mut data, "kx", frames.iter().map(|f| f.knee.0));
    push_array(&mut data, "kz", frames.iter().map(|f| f.knee.1));
    push_array(&mut data, "fx", frames.iter().map(|f| f.toe.0));
    push_array(&mut data, "fz", frames.iter().map(|f| f.toe.1));
    push_array(
        &mut data,
        "c",
        frames.iter().map(|f| f64::from(u8::from(f.stance))),
    );
    data.push('}');
    let title = title
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>HOPPY side view: {title}</title>
<style>
body {{ font-family: sans-serif; margin: 1em; background: #fafafa; }}
canvas {{ background: #fff; border: 1px solid #ccc; display: block; }}
#bar {{ margin: 0.5em 0; display: flex; gap: 0.8em; align-items: center; }}
#slider {{ width: 500px; }}
</style></head>
<body>
<h2>HOPPY side view: {title}</h2>
<canvas id="view" width="960" height="420"></canvas>
<div id="bar">
<button id="play">pause</button>
<label>speed <select id="rate"><option>0.1</option><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option></select>x</label>
<input id="slider" type="range" min="0" max="0" value="0">
<span id="time"></span>
</div>
<p>Hip (blue), thigh and shank; the toe is red in stance. The view follows the hip along the
boom circle (x: arc length travelled, m; z: height, m).</p>
<script>
const D = {data};
const N = D.t.length;
const cv = document.getElementById('view'), g = cv.getContext('2d');
const slider = document.getElementById('slider'), label = document.getElementById('time');
const btn = document.getElementById('play'), rate = document.getElementById('rate');
slider.max = Math.max(0, N - 1);
const S = 900; // pixels per metre
let i = 0, playing = N > 1, simT = N ? D.t[0] : 0, last = null;
function draw() {{
  g.clearRect(0, 0, cv.width, cv.height);
  if (!N) {{ g.fillText('no joint states in the bag', 20, 20); return; }}
  const ox = cv.width / 2 - D.hx[i] * S, oy = cv.height - 40;
  const X = x => ox + x * S, Z = z => oy - z * S;
  g.strokeStyle = '#888'; g.lineWidth = 1; g.beginPath();
  g.moveTo(0, Z(0)); g.lineTo(cv.width, Z(0)); g.stroke();
  g.fillStyle = '#888'; g.font = '12px sans-serif';
  const first = Math.floor((D.hx[i] - cv.width / 2 / S) * 10) / 10;
  for (let m = first; m < first + cv.width / S + 0.2; m += 0.1) {{
    g.beginPath(); g.moveTo(X(m), Z(0)); g.lineTo(X(m), Z(0) + 8); g.stroke();
    g.fillText(m.toFixed(1), X(m) - 10, Z(0) + 22);
  }}
  g.lineCap = 'round';
  g.strokeStyle = '#333'; g.lineWidth = 9; g.beginPath();
  g.moveTo(X(D.hx[i]), Z(D.hz[i])); g.lineTo(X(D.kx[i]), Z(D.kz[i])); g.stroke();
  g.lineWidth = 6; g.beginPath();
  g.moveTo(X(D.kx[i]), Z(D.kz[i])); g.lineTo(X(D.fx[i]), Z(D.fz[i])); g.stroke();
  g.fillStyle = '#1f77b4'; g.beginPath(); g.arc(X(D.hx[i]), Z(D.hz[i]), 10, 0, 7); g.fill();
  g.fillStyle = '#555'; g.beginPath(); g.arc(X(D.kx[i]), Z(D.kz[i]), 6, 0, 7); g.fill();
  g.fillStyle = D.c[i] ? '#d62728' : '#2ca02c'; g.beginPath(); g.arc(X(D.fx[i]), Z(D.fz[i]), 6, 0, 7); g.fill();
  label.textContent = 't = ' + D.t[i].toFixed(3) + ' s  ' + (D.c[i] ? 'stance' : 'flight') +
    '  hip height ' + D.hz[i].toFixed(3) + ' m';
  slider.value = i;
}}
function tick(now) {{
  if (playing && last !== null && N > 1) {{
    simT += (now - last) / 1000 * parseFloat(rate.value);
    if (simT > D.t[N - 1]) simT = D.t[0];
    while (i < N - 1 && D.t[i + 1] <= simT) i++;
    while (i > 0 && D.t[i] > simT) i--;
  }}
  last = now; draw(); requestAnimationFrame(tick);
}}
btn.onclick = () => {{ playing = !playing; btn.textContent = playing ? 'pause' : 'play'; }};
slider.oninput = () => {{ i = parseInt(slider.value); simT = D.t[i]; }};
requestAnimationFrame(tick);
</script>
</body></html>
"#
    )
}
