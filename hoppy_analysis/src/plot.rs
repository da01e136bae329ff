//! PNG figures with `plotters` (bitmap backend, embedded DejaVu Sans font).

use std::path::Path;
use std::sync::OnceLock;

use hoppy_description::{Actuator, HoppyModel, TorquePolygon};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::output_err;
use crate::hops::stance_intervals;
use crate::{Report, Result};

const FONT: &str = "sans-serif";
const STANCE: RGBColor = RGBColor(225, 225, 225);
const HIP: RGBColor = RGBColor(31, 119, 180);
const KNEE: RGBColor = RGBColor(214, 39, 40);
const OTHER: RGBColor = RGBColor(44, 160, 44);

/// Registers the embedded font once (plotters' `ab_glyph` backend has no system fonts).
fn fonts() -> std::result::Result<(), String> {
    static DONE: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            let bytes = match style {
                FontStyle::Bold => dejavu::sans::bold(),
                _ => dejavu::sans::regular(),
            };
            plotters::style::register_font(FONT, style, bytes)
                .map_err(|_| "the embedded font does not load".to_owned())?;
        }
        Ok(())
    })
    .clone()
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

struct Line<'a> {
    label: &'a str,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

/// A time panel with stance phases shaded.
fn time_panel(
    area: &Area<'_>,
    title: &str,
    y_label: &str,
    stance: &[(f64, f64)],
    t_range: (f64, f64),
    lines: &[Line<'_>],
) -> std::result::Result<(), String> {
    let (y0, y1) = range(lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(t_range.0..t_range.1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_label)
        .label_style((FONT, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(
            stance
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], STANCE.filled())),
        )
        .map_err(|e| e.to_string())?;
    for line in lines {
        let color = line.color;
        chart
            .draw_series(LineSeries::new(
                line.points.iter().copied().filter(|p| p.1.is_finite()),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(line.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Vertices of the polygon `speed_coeff w + torque_coeff tau <= bound` (w, tau), in order.
pub fn polygon_vertices(polygon: &TorquePolygon) -> Vec<(f64, f64)> {
    let rows = polygon.rows();
    let mut pts = Vec::new();
    for (i, a) in rows.iter().enumerate() {
        for b in &rows[i + 1..] {
            let det = a.speed_coeff * b.torque_coeff - a.torque_coeff * b.speed_coeff;
            if det.abs() < 1e-12 {
                continue;
            }
            let w = (a.bound * b.torque_coeff - a.torque_coeff * b.bound) / det;
            let tau = (a.speed_coeff * b.bound - a.bound * b.speed_coeff) / det;
            if rows
                .iter()
                .all(|r| r.speed_coeff * w + r.torque_coeff * tau <= r.bound + 1e-9)
            {
                pts.push((w, tau));
            }
        }
    }
    let n = pts.len().max(1) as f64;
    let c = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    pts.sort_by(|p, q| {
        (p.1 - c.1)
            .atan2(p.0 - c.0)
            .total_cmp(&(q.1 - c.1).atan2(q.0 - c.0))
    });
    pts.dedup_by(|p, q| (p.0 - q.0).abs() < 1e-9 && (p.1 - q.1).abs() < 1e-9);
    pts
}

fn torque_speed_panel(
    area: &Area<'_>,
    title: &str,
    polygon: &[(f64, f64)],
    points: &[(f64, f64)],
    color: RGBColor,
) -> std::result::Result<(), String> {
    let (x0, x1) = range(
        polygon
            .iter()
            .map(|p| p.0)
            .chain(points.iter().map(|p| p.0)),
    );
    let (y0, y1) = range(
        polygon
            .iter()
            .map(|p| p.1)
            .chain(points.iter().map(|p| p.1)),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("joint speed (rad/s)")
        .y_desc("joint torque (N m)")
        .label_style((FONT, 14))
        .draw()
        .map_err(|e| e.to_string())?;
    let mut closed = polygon.to_vec();
    if let Some(&first) = polygon.first() {
        closed.push(first);
    }
    chart
        .draw_series(std::iter::once(Polygon::new(
            polygon.to_vec(),
            RGBColor(255, 236, 179).mix(0.6).filled(),
        )))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(closed, BLACK.stroke_width(2)))
        .map_err(|e| e.to_string())?
        .label("actuator limits")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite()),
            color.stroke_width(1),
        ))
        .map_err(|e| e.to_string())?
        .label("trajectory")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The original simulator's figure: speed, joint torques, joint speeds, joint angles (stance
/// shaded) and the torque-speed trajectories inside the actuator polygons.
pub fn plot_figure(report: &Report, model: &HoppyModel, path: &Path) -> Result<()> {
    fonts().map_err(output_err(path))?;
    let draw = || -> std::result::Result<(), String> {
        let data = &report.data;
        let j = &data.joints;
        let radius = model.boom_radius();
        let stance = stance_intervals(data);
        let t_range = match (j.t.first(), j.t.last()) {
            (Some(&a), Some(&b)) if b > a => (a, b),
            _ => (0.0, 1.0),
        };
        let torques = report.joint_torques(model);
        let series = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
            j.t.iter().enumerate().map(|(k, &t)| (t, f(k))).collect()
        };
        let root = BitMapBackend::new(path, (1600, 1500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((3, 2));
        time_panel(
            &areas[0],
            "Forward speed",
            "speed (m/s)",
            &stance,
            t_range,
            &[Line {
                label: "dq1 * Rboom",
                color: OTHER,
                points: series(&|k| j.dq[k][0] * radius),
            }],
        )?;
        time_panel(
            &areas[1],
            "Joint torques",
            "torque (N m)",
            &stance,
            t_range,
            &[
                Line {
                    label: "hip",
                    color: HIP,
                    points: series(&|k| torques[k][0]),
                },
                Line {
                    label: "knee",
                    color: KNEE,
                    points: series(&|k| torques[k][1]),
                },
            ],
        )?;
        time_panel(
            &areas[2],
            "Joint speeds",
            "speed (rad/s)",
            &stance,
            t_range,
            &[
                Line {
                    label: "hip",
                    color: HIP,
                    points: series(&|k| j.dq[k][2]),
                },
                Line {
                    label: "knee",
                    color: KNEE,
                    points: series(&|k| j.dq[k][3]),
                },
            ],
        )?;
        time_panel(
            &areas[3],
            "Joint angles",
            "angle (rad)",
            &stance,
            t_range,
            &[
                Line {
                    label: "boom pitch",
                    color: OTHER,
                    points: series(&|k| j.q[k][1]),
                },
                Line {
                    label: "hip",
                    color: HIP,
                    points: series(&|k| j.q[k][2]),
                },
                Line {
                    label: "knee",
                    color: KNEE,
                    points: series(&|k| j.q[k][3]),
                },
            ],
        )?;
        for (n, (actuator, color)) in [(Actuator::Hip, HIP), (Actuator::Knee, KNEE)]
            .into_iter()
            .enumerate()
        {
            let polygon = polygon_vertices(&model.motor(actuator).polygon);
            let points: Vec<(f64, f64)> = (0..j.t.len())
                .map(|k| (j.dq[k][2 + n], torques[k][n]))
                .collect();
            torque_speed_panel(
                &areas[4 + n],
                &format!("{} torque-speed", actuator.name()),
                &polygon,
                &points,
                color,
            )?;
        }
        root.present().map_err(|e| e.to_string())
    };
    draw().map_err(output_err(path))
}

/// The paper's experiment panels over one or more runs: stance duration vs speed (per hop)
/// and speed vs commanded horizontal force (per hop, and per run's mean).
pub fn plot_experiments(reports: &[&Report], path: &Path) -> Result<()> {
    fonts().map_err(output_err(path))?;
    let draw = || -> std::result::Result<(), String> {
        let root = BitMapBackend::new(path, (1600, 650)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (left, right) = root.split_horizontally(800);
        let stance: Vec<(f64, f64)> = reports
            .iter()
            .flat_map(|r| r.summary.stance_vs_speed.iter().copied())
            .collect();
        let (x0, x1) = range(stance.iter().map(|p| p.0));
        let (y0, y1) = range(stance.iter().map(|p| p.1));
        let mut chart = ChartBuilder::on(&left)
            .caption("Stance duration vs speed", (FONT, 22))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("hop speed (m/s)")
            .y_desc("stance duration (s)")
            .label_style((FONT, 14))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(stance.iter().map(|&p| Circle::new(p, 4, HIP.filled())))
            .map_err(|e| e.to_string())?;

        let per_hop: Vec<(f64, f64)> = reports
            .iter()
            .flat_map(|r| r.hops.iter().map(|h| (h.commanded_fx_n, h.speed_mps)))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let per_run: Vec<(f64, f64)> = reports
            .iter()
            .map(|r| {
                let v = if r.summary.lap_speed_mps.is_finite() {
                    r.summary.lap_speed_mps
                } else {
                    r.summary.hop_speed_mps.mean
                };
                (r.summary.commanded_fx_n, v)
            })
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let (x0, x1) = range(per_hop.iter().chain(&per_run).map(|p| p.0));
        let (y0, y1) = range(per_hop.iter().chain(&per_run).map(|p| p.1));
        let mut chart = ChartBuilder::on(&right)
            .caption("Speed vs commanded horizontal force", (FONT, 22))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("commanded horizontal force peak (N)")
            .y_desc("speed (m/s)")
            .label_style((FONT, 14))
            .draw()
            .map_err(|e| e.to_string())?;
        if per_hop.is_empty() && per_run.is_empty() {
            let style = TextStyle::from((FONT, 20)).color(&BLACK);
            right
                .draw_text(
                    "no commanded horizontal force in the bag(s)",
                    &style,
                    (200, 320),
                )
                .map_err(|e| e.to_string())?;
        }
        chart
            .draw_series(
                per_hop
                    .iter()
                    .map(|&p| Circle::new(p, 3, HIP.mix(0.5).filled())),
            )
            .map_err(|e| e.to_string())?
            .label("per hop")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, HIP.filled()));
        chart
            .draw_series(
                per_run
                    .iter()
                    .map(|&p| TriangleMarker::new(p, 8, KNEE.filled())),
            )
            .map_err(|e| e.to_string())?
            .label("per run (lap timing)")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, KNEE.filled()));
        chart
            .configure_series_labels()
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    };
    draw().map_err(output_err(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hip_polygon_vertices_match_the_model_spec() {
        // |tau| <= 4.3578, |tau + 0.1391 w| <= 3.3356: a parallelogram.
        let p = TorquePolygon::symmetric(4.3578, 0.1391, 3.3356);
        let v = polygon_vertices(&p);
        assert_eq!(v.len(), 4, "{v:?}");
        for (w, tau) in &v {
            assert!((tau.abs() - 4.3578).abs() < 1e-9);
            assert!(((tau + 0.1391 * w).abs() - 3.3356).abs() < 1e-9);
        }
    }
}
