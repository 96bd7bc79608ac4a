//! The SVG plot of `marrow bench --plot`: median frame time against crowd size, one line per
//! skinning path, method and animation, both axes logarithmic.

use super::bench::BenchReport;
use std::fmt::Write;

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 440.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

fn colour(path: &str) -> &'static str {
    match path {
        "vertex" => "#d1495b",
        "compute" => "#00798c",
        _ => "#8d8d8d",
    }
}

/// Powers of ten from below `lo` to above `hi`, as (exponent) bounds.
fn decades(lo: f64, hi: f64) -> (i32, i32) {
    let a = lo.log10().floor() as i32;
    let b = (hi.log10().ceil() as i32).max(a + 1);
    (a, b)
}

fn label(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

pub fn svg(r: &BenchReport) -> String {
    let points: Vec<(f64, f64)> = r
        .configs
        .iter()
        .map(|c| (c.instances as f64, c.frame_ms.median.max(1e-4)))
        .collect();
    let fold = |f: fn(&(f64, f64)) -> f64, min: bool| {
        points
            .iter()
            .map(f)
            .fold(if min { f64::MAX } else { f64::MIN }, |a, b| {
                if min {
                    a.min(b)
                } else {
                    a.max(b)
                }
            })
    };
    let (x0, x1) = decades(fold(|p| p.0, true), fold(|p| p.0, false));
    let (y0, y1) = decades(fold(|p| p.1, true), fold(|p| p.1, false));
    let plot_w = WIDTH - LEFT - RIGHT;
    let plot_h = HEIGHT - TOP - BOTTOM;
    let x = |v: f64| LEFT + (v.log10() - x0 as f64) / (x1 - x0) as f64 * plot_w;
    let y = |v: f64| TOP + plot_h - (v.log10() - y0 as f64) / (y1 - y0) as f64 * plot_h;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{} on {}, {}x{}: median frame time</text>"#,
        LEFT + plot_w / 2.0,
        escape(&r.model),
        escape(&r.device.name),
        r.width,
        r.height
    );
    for e in x0..=x1 {
        let v = 10f64.powi(e);
        let px = x(v);
        let _ = writeln!(
            s,
            r##"<line x1="{px:.1}" y1="{TOP}" x2="{px:.1}" y2="{:.1}" stroke="#e4e4e4"/><text x="{px:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            TOP + plot_h,
            TOP + plot_h + 18.0,
            label(v)
        );
    }
    for e in y0..=y1 {
        let v = 10f64.powi(e);
        let py = y(v);
        let _ = writeln!(
            s,
            r##"<line x1="{LEFT}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="#e4e4e4"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            LEFT + plot_w,
            LEFT - 8.0,
            py + 4.0,
            label(v)
        );
    }
    let _ = writeln!(
        s,
        r##"<rect x="{LEFT}" y="{TOP}" width="{plot_w}" height="{plot_h}" fill="none" stroke="#444"/>"##
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">instances</text>"#,
        LEFT + plot_w / 2.0,
        HEIGHT - 18.0
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(20 {:.1}) rotate(-90)" text-anchor="middle">frame time (ms)</text>"#,
        TOP + plot_h / 2.0
    );
    // One series per path, method and animation.
    let mut series: Vec<(&str, &str, &str)> = Vec::new();
    for c in &r.configs {
        let key = (c.skinning, c.skinning_method, c.animation.as_str());
        if !series.contains(&key) {
            series.push(key);
        }
    }
    for (k, &(path, method, animation)) in series.iter().enumerate() {
        let mut line: Vec<(f64, f64)> = r
            .configs
            .iter()
            .filter(|c| {
                (c.skinning, c.skinning_method, c.animation.as_str()) == (path, method, animation)
            })
            .map(|c| (x(c.instances as f64), y(c.frame_ms.median.max(1e-4))))
            .collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        let colour = colour(path);
        let joined: Vec<String> = line.iter().map(|(a, b)| format!("{a:.1},{b:.1}")).collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"{}/>"#,
            joined.join(" "),
            // A baked animation's series is dashed beside its path's exact one, another method's
            // dotted beside linear blending's (a baked series of either method is dashed; its
            // label names the method).
            if animation != "exact" {
                r#" stroke-dasharray="6 3""#
            } else if method != "linear" && path != "none" {
                r#" stroke-dasharray="2 3""#
            } else {
                ""
            }
        );
        for (a, b) in &line {
            let _ = writeln!(
                s,
                r#"<circle cx="{a:.1}" cy="{b:.1}" r="3.5" fill="{colour}"/>"#
            );
        }
        let ly = TOP + 16.0 + 20.0 * k as f64;
        let lx = LEFT + plot_w + 16.0;
        let _ = writeln!(
            s,
            r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{colour}" stroke-width="2"/><text x="{}" y="{}">{path}{}{}</text>"#,
            lx + 24.0,
            lx + 30.0,
            ly + 4.0,
            if method == "linear" || path == "none" {
                String::new()
            } else {
                format!(" {method}")
            },
            if animation == "exact" {
                String::new()
            } else {
                format!(" {animation}")
            }
        );
    }
    s.push_str("</svg>\n");
    s
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
