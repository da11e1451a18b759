//! Small, dependency-light PNG plots (line plots, x-y paths, polygons) for reports: a software
//! canvas, the 8x8 bitmap font of `font8x8`, and `png` to write the file. Enough for the
//! figures a control engineer expects from the thesis (Figures 7.6-7.8, 9.1-9.4), with no system
//! fonts and no GPU.

use font8x8::legacy::BASIC_LEGACY;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// Colours used across the figures.
pub mod colors {
    use super::Rgb;
    /// Axes and text.
    pub const BLACK: Rgb = [20, 20, 20];
    /// Grid lines.
    pub const GRID: Rgb = [225, 225, 225];
    /// Limits (the thesis draws them red).
    pub const RED: Rgb = [210, 40, 40];
    /// Main series.
    pub const BLUE: Rgb = [30, 90, 200];
    /// Second series, and the left side (the thesis colours the left leg blue, the right green).
    pub const GREEN: Rgb = [30, 150, 60];
    /// Third series.
    pub const MAGENTA: Rgb = [190, 40, 170];
    /// Fourth series.
    pub const ORANGE: Rgb = [230, 130, 20];
    /// Shading of double support.
    pub const SHADE: Rgb = [238, 238, 246];
    /// Grey outlines.
    pub const GREY: Rgb = [130, 130, 130];
}

/// A white RGB image.
#[derive(Clone, Debug)]
pub struct Canvas {
    /// Width [px].
    pub width: usize,
    /// Height [px].
    pub height: usize,
    pixels: Vec<Rgb>,
}

impl Canvas {
    /// A white canvas.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            pixels: vec![[255; 3]; width * height],
        }
    }

    /// A canvas holding an RGBA image (alpha dropped).
    pub fn from_rgba(width: usize, height: usize, rgba: &[u8]) -> Self {
        Self {
            width,
            height,
            pixels: rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect(),
        }
    }

    /// The image as RGBA rows (opaque).
    pub fn to_rgba(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect()
    }

    /// Copies an RGBA image of `w` x `h` pixels to (x0, y0), clipped to the canvas.
    pub fn blit_rgba(&mut self, x0: usize, y0: usize, w: usize, h: usize, rgba: &[u8]) {
        for y in 0..h.min(self.height.saturating_sub(y0)) {
            for x in 0..w.min(self.width.saturating_sub(x0)) {
                let i = 4 * (y * w + x);
                self.pixels[(y0 + y) * self.width + x0 + x] = [rgba[i], rgba[i + 1], rgba[i + 2]];
            }
        }
    }

    /// Colour of pixel (x, y).
    pub fn pixel(&self, x: usize, y: usize) -> Rgb {
        self.pixels[y * self.width + x]
    }

    fn blend(&mut self, x: i64, y: i64, c: Rgb, alpha: f64) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 || alpha <= 0.0 {
            return;
        }
        let p = &mut self.pixels[y as usize * self.width + x as usize];
        let a = alpha.min(1.0);
        for k in 0..3 {
            p[k] = (f64::from(p[k]) * (1.0 - a) + f64::from(c[k]) * a).round() as u8;
        }
    }

    /// Fills a rectangle (pixel coordinates, clipped).
    pub fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb) {
        let (xa, xb) = (x0.min(x1).round() as i64, x0.max(x1).round() as i64);
        let (ya, yb) = (y0.min(y1).round() as i64, y0.max(y1).round() as i64);
        for y in ya..yb {
            for x in xa..xb {
                self.blend(x, y, c, 1.0);
            }
        }
    }

    /// An anti-aliased line of `width` pixels (distance-based coverage).
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb, width: f64) {
        if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
            return;
        }
        let r = 0.5 * width;
        let (xa, xb) = (
            (x0.min(x1) - r - 1.0).floor() as i64,
            (x0.max(x1) + r + 1.0).ceil() as i64,
        );
        let (ya, yb) = (
            (y0.min(y1) - r - 1.0).floor() as i64,
            (y0.max(y1) + r + 1.0).ceil() as i64,
        );
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len2 = dx * dx + dy * dy;
        // Long lines outside the canvas would loop over empty space: clip the box first.
        let (xa, xb) = (xa.max(0), xb.min(self.width as i64));
        let (ya, yb) = (ya.max(0), yb.min(self.height as i64));
        for y in ya..yb {
            for x in xa..xb {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = if len2 > 0.0 {
                    (((px - x0) * dx + (py - y0) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (qx, qy) = (x0 + t * dx - px, y0 + t * dy - py);
                let d = (qx * qx + qy * qy).sqrt();
                self.blend(x, y, c, r + 0.5 - d);
            }
        }
    }

    /// A polyline.
    pub fn polyline(&mut self, pts: &[(f64, f64)], c: Rgb, width: f64) {
        for w in pts.windows(2) {
            self.line(w[0].0, w[0].1, w[1].0, w[1].1, c, width);
        }
    }

    /// A filled disc.
    pub fn dot(&mut self, x: f64, y: f64, radius: f64, c: Rgb) {
        let r = radius.ceil() as i64 + 1;
        for yy in -r..=r {
            for xx in -r..=r {
                let d = ((xx as f64).powi(2) + (yy as f64).powi(2)).sqrt();
                self.blend(
                    x.round() as i64 + xx,
                    y.round() as i64 + yy,
                    c,
                    radius + 0.5 - d,
                );
            }
        }
    }

    /// Text in the 8x8 font, `scale` pixels per font pixel, top-left at (x, y).
    pub fn text(&mut self, x: f64, y: f64, s: &str, c: Rgb, scale: usize) {
        let mut cx = x.round() as i64;
        let cy = y.round() as i64;
        for ch in s.chars() {
            let glyph = BASIC_LEGACY[if (ch as usize) < 128 {
                ch as usize
            } else {
                b'?' as usize
            }];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                self.blend(
                                    cx + (col * scale + sx) as i64,
                                    cy + (row * scale + sy) as i64,
                                    c,
                                    1.0,
                                );
                            }
                        }
                    }
                }
            }
            cx += (8 * scale) as i64;
        }
    }

    /// Width of `s` in pixels at `scale`.
    pub fn text_width(s: &str, scale: usize) -> f64 {
        (s.chars().count() * 8 * scale) as f64
    }

    /// Encodes the canvas as PNG bytes.
    pub fn to_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().expect("PNG header to memory");
            let raw: Vec<u8> = self.pixels.iter().flatten().copied().collect();
            w.write_image_data(&raw).expect("PNG data to memory");
        }
        out
    }
}

/// "Nice" tick values covering [lo, hi] (1, 2, 5 times a power of ten).
pub fn ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    // The finest 1-2-5 step that gives at most target + 1 intervals.
    let limit = (target + 1) as f64;
    let step = [1.0, 2.0, 5.0, 10.0, 20.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| (hi - lo) / s <= limit)
        .unwrap_or(20.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{v:.decimals$}");
    if s == "-0" { "0".into() } else { s }
}

/// A plot area inside a canvas: data ranges mapped to a pixel rectangle.
#[derive(Clone, Copy, Debug)]
pub struct Axes {
    /// Pixel rectangle: left, top, width, height.
    pub rect: (f64, f64, f64, f64),
    /// Data x range.
    pub x: (f64, f64),
    /// Data y range.
    pub y: (f64, f64),
}

impl Axes {
    /// Axes over `rect` for data ranges `x` and `y` (padded if empty).
    pub fn new(rect: (f64, f64, f64, f64), x: (f64, f64), y: (f64, f64)) -> Self {
        let pad = |r: (f64, f64)| {
            if r.1 - r.0 > 1e-12 {
                r
            } else {
                (r.0 - 0.5, r.1 + 0.5)
            }
        };
        Self {
            rect,
            x: pad(x),
            y: pad(y),
        }
    }

    /// Pixel position of data point (x, y).
    pub fn px(&self, x: f64, y: f64) -> (f64, f64) {
        let (l, t, w, h) = self.rect;
        (
            l + (x - self.x.0) / (self.x.1 - self.x.0) * w,
            t + h - (y - self.y.0) / (self.y.1 - self.y.0) * h,
        )
    }

    /// Frame, grid, tick labels, axis labels and title.
    pub fn draw_frame(&self, c: &mut Canvas, title: &str, xlabel: &str, ylabel: &str) {
        let (l, t, w, h) = self.rect;
        let xt = ticks(self.x.0, self.x.1, 6);
        let yt = ticks(self.y.0, self.y.1, 4);
        let xs = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
        let ys = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
        for &v in &xt {
            let (x, _) = self.px(v, self.y.0);
            c.line(x, t, x, t + h, colors::GRID, 1.0);
            let s = tick_label(v, xs);
            c.text(
                x - Canvas::text_width(&s, 1) / 2.0,
                t + h + 4.0,
                &s,
                colors::BLACK,
                1,
            );
        }
        for &v in &yt {
            let (_, y) = self.px(self.x.0, v);
            c.line(l, y, l + w, y, colors::GRID, 1.0);
            let s = tick_label(v, ys);
            c.text(
                l - Canvas::text_width(&s, 1) - 4.0,
                y - 4.0,
                &s,
                colors::BLACK,
                1,
            );
        }
        c.polyline(
            &[(l, t), (l + w, t), (l + w, t + h), (l, t + h), (l, t)],
            colors::BLACK,
            1.0,
        );
        c.text(l, t - 12.0, title, colors::BLACK, 1);
        c.text(
            l + w - Canvas::text_width(xlabel, 1),
            t + h + 16.0,
            xlabel,
            colors::GREY,
            1,
        );
        if !ylabel.is_empty() {
            c.text(l + 4.0, t + 4.0, ylabel, colors::GREY, 1);
        }
    }

    /// A data series as a line, clipped to the axes' y range.
    pub fn series(&self, c: &mut Canvas, xs: &[f64], ys: &[f64], color: Rgb, width: f64) {
        let pts: Vec<(f64, f64)> = xs
            .iter()
            .zip(ys)
            .map(|(x, y)| self.px(*x, y.clamp(self.y.0, self.y.1)))
            .collect();
        c.polyline(&pts, color, width);
    }

    /// A horizontal line at data y, dashed when `dash` > 0 pixels.
    pub fn hline(&self, c: &mut Canvas, y: f64, color: Rgb, dash: f64) {
        if y < self.y.0 || y > self.y.1 {
            return;
        }
        let (x0, py) = self.px(self.x.0, y);
        let (x1, _) = self.px(self.x.1, y);
        if dash <= 0.0 {
            c.line(x0, py, x1, py, color, 1.5);
            return;
        }
        let mut x = x0;
        while x < x1 {
            c.line(x, py, (x + dash).min(x1), py, color, 1.5);
            x += 2.0 * dash;
        }
    }

    /// Shades the x interval [a, b] over the full height.
    pub fn shade_x(&self, c: &mut Canvas, a: f64, b: f64, color: Rgb) {
        let (xa, t) = self.px(a.max(self.x.0), self.y.1);
        let (xb, bottom) = self.px(b.min(self.x.1), self.y.0);
        c.fill_rect(xa, t, xb, bottom, color);
    }
}

/// A legend box: (label, colour) rows at the top-right of `axes`.
pub fn legend(c: &mut Canvas, axes: &Axes, rows: &[(&str, Rgb)]) {
    let (l, t, w, _) = axes.rect;
    let width = rows
        .iter()
        .map(|(s, _)| Canvas::text_width(s, 1))
        .fold(0.0, f64::max)
        + 30.0;
    let x = l + w - width - 6.0;
    let mut y = t + 6.0;
    c.fill_rect(
        x - 4.0,
        y - 4.0,
        x + width,
        y + 12.0 * rows.len() as f64 + 2.0,
        [255, 255, 255],
    );
    for (label, color) in rows {
        c.line(x, y + 4.0, x + 18.0, y + 4.0, *color, 2.0);
        c.text(x + 24.0, y, label, colors::BLACK, 1);
        y += 12.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        assert_eq!(
            ticks(0.0, 30.0, 6),
            vec![0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0]
        );
        assert_eq!(ticks(-41.4, 41.4, 4), vec![-40.0, -20.0, 0.0, 20.0, 40.0]);
        let t = ticks(-0.013, 0.047, 4);
        assert!(t.iter().all(|v| (-0.013..=0.047).contains(v)));
        assert!((t[1] - t[0] - 0.02).abs() < 1e-12);
    }

    #[test]
    fn lines_and_text_put_ink_where_asked() {
        let mut c = Canvas::new(100, 60);
        c.line(10.0, 10.0, 90.0, 10.0, colors::RED, 2.0);
        assert_eq!(c.pixel(50, 10), colors::RED);
        assert_eq!(c.pixel(50, 30), [255, 255, 255]);
        c.text(10.0, 30.0, "A", colors::BLACK, 2);
        let inked = (30..46)
            .flat_map(|y| (10..26).map(move |x| (x, y)))
            .filter(|&(x, y)| c.pixel(x, y) != [255; 3])
            .count();
        assert!(inked > 20, "{inked}");
        let png = c.to_png();
        assert_eq!(&png[1..4], b"PNG");
    }
}
