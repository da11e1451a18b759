//! What keeps the app's plots cheap as a run grows (issue 18, Fast): a plot is built only when
//! some of it is on screen, and its lines carry at most about one point per two pixels of its
//! width, the extremes of each stretch of samples kept so that spikes stay visible.

/// Whether a plot `height` points tall, the ui's width wide, at the ui's cursor would be seen
/// (inside the scroll area's view). When not, its space is reserved instead, so the panel
/// scrolls as if it were drawn, and none of its lines is built or tessellated.
pub(crate) fn on_screen(ui: &mut egui::Ui, height: f32) -> bool {
    let size = egui::vec2(ui.available_width(), height);
    let rect = egui::Rect::from_min_size(ui.cursor().min, size);
    if ui.is_rect_visible(rect) {
        true
    } else {
        ui.allocate_space(size);
        false
    }
}

/// Shows `plot` at `height` points with `build`'s lines when it is [`on_screen`]; else only
/// reserves its space.
pub(crate) fn show<'a, R>(
    ui: &mut egui::Ui,
    height: f32,
    plot: egui_plot::Plot<'a>,
    build: impl FnOnce(&mut egui_plot::PlotUi<'a>) -> R + 'a,
) {
    if on_screen(ui, height) {
        plot.height(height).show(ui, build);
    }
}

/// The most points a line of a plot as wide as the ui keeps: one per two pixels (a lowest and
/// a highest point every four pixels), at least 200. On a software rasteriser the plot lines'
/// triangles are most of a frame's drawing (about 0.5 us each in SwiftShader); one point per
/// pixel drew the page at 20.9-21.6 frames/s against 24.1-24.3 with this (docs/web.md, "Fast").
pub(crate) fn points_for(ui: &egui::Ui) -> usize {
    let pixels = ui.available_width() * ui.ctx().pixels_per_point();
    (pixels as usize / PIXELS_PER_LINE_POINT).max(200)
}

/// Pixels of a plot's width per point of its lines ([`points_for`]; not egui's points, the
/// UI's unit of length).
const PIXELS_PER_LINE_POINT: usize = 2;

/// At most `max` + 2 of `points` (in order): the first and the last, and of each of
/// `max / 2` equal stretches of the rest its lowest and its highest point (in their order), so
/// the line's envelope is the full data's. A stretch with no finite value gives one NaN point
/// (a gap in the line, as in the data). Shorter input comes back as it is.
pub(crate) fn decimated(points: Vec<[f64; 2]>, max: usize) -> Vec<[f64; 2]> {
    let max = max.max(4);
    if points.len() <= max + 2 {
        return points;
    }
    let (first, last) = (points[0], points[points.len() - 1]);
    let inner = &points[1..points.len() - 1];
    let stretches = max / 2;
    let per = inner.len().div_ceil(stretches);
    let mut out = Vec::with_capacity(2 * stretches + 2);
    out.push(first);
    for chunk in inner.chunks(per) {
        let finite = || chunk.iter().enumerate().filter(|(_, p)| p[1].is_finite());
        let low = finite().min_by(|a, b| a.1[1].total_cmp(&b.1[1]));
        let high = finite().max_by(|a, b| a.1[1].total_cmp(&b.1[1]));
        match (low, high) {
            (Some((i, lo)), Some((j, _))) if i == j => out.push(*lo),
            (Some((i, lo)), Some((j, hi))) => {
                if i < j {
                    out.extend([*lo, *hi]);
                } else {
                    out.extend([*hi, *lo]);
                }
            }
            _ => out.push([chunk[0][0], f64::NAN]),
        }
    }
    out.push(last);
    out
}

#[cfg(test)]
mod tests {
    use super::decimated;

    #[test]
    fn short_lines_are_kept_whole() {
        let line: Vec<[f64; 2]> = (0..50).map(|i| [i as f64, (i * i) as f64]).collect();
        assert_eq!(decimated(line.clone(), 100), line);
    }

    #[test]
    fn long_lines_keep_their_ends_their_extremes_and_their_order() {
        // 10 000 samples of a slow sine with one spike up and one down.
        let mut line: Vec<[f64; 2]> = (0..10_000)
            .map(|i| [i as f64 * 0.01, (i as f64 * 0.001).sin()])
            .collect();
        line[3_333][1] = 7.0;
        line[6_666][1] = -5.0;
        let out = decimated(line.clone(), 400);
        assert!(out.len() <= 402, "{} points", out.len());
        assert_eq!(out[0], line[0]);
        assert_eq!(out[out.len() - 1], line[line.len() - 1]);
        assert!(out.iter().any(|p| p[1] == 7.0) && out.iter().any(|p| p[1] == -5.0));
        assert!(
            out.windows(2).all(|w| w[0][0] <= w[1][0]),
            "time runs forward"
        );
        // Every kept point is one of the data's.
        assert!(out.iter().all(|p| line.contains(p)));
        // The envelope: each stretch's lowest and highest value are among the kept ones.
        let kept_max = out.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        let data_max = line.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        assert_eq!(kept_max, data_max);
    }

    #[test]
    fn gaps_stay_gaps() {
        let line: Vec<[f64; 2]> = (0..1_000)
            .map(|i| {
                [
                    i as f64,
                    if (400..600).contains(&i) {
                        f64::NAN
                    } else {
                        1.0
                    },
                ]
            })
            .collect();
        let out = decimated(line, 20);
        assert!(out.iter().any(|p| p[1].is_nan()), "{out:?}");
        assert!(out.len() <= 22);
    }
}
