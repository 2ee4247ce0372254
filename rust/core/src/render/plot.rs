//! The training loss plot: one line per loss over the iterations, log-scale y, legend. Each
//! iteration's value is drawn faint and a centred moving mean over it bold, since per-batch
//! losses are too noisy to read a trend from. Drawn by plotters into an RGB buffer with the
//! bundled font, then written with the PNG helper.

use super::font::register_plot_font;
use super::image::{write_png, Channels, Image};
use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

const WIDTH: u32 = 1000;
const HEIGHT: u32 = 620;

/// Writes the PNG plot of named series of (iteration, value). Values <= 0 or not finite cannot
/// sit on a log scale and are left out (a series with none left keeps its legend entry).
pub fn plot_losses<'a, N: AsRef<str> + 'a>(
    path: &Path,
    series: impl IntoIterator<Item = (&'a N, &'a Vec<(usize, f64)>)>,
) -> Result<()> {
    let series: Vec<(&str, Vec<(usize, f64)>)> = series
        .into_iter()
        .map(|(n, s)| (n.as_ref(), s.iter().copied().filter(|&(_, v)| v > 0.0 && v.is_finite()).collect()))
        .collect();
    let image = draw(&series)?;
    write_png(path, &image)
}

fn draw(series: &[(&str, Vec<(usize, f64)>)]) -> Result<Image> {
    register_plot_font();
    let points = series.iter().flat_map(|(_, s)| s.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0usize, f64::INFINITY, 0.0f64);
    for &(x, y) in points {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if x0 > x1 {
        // nothing to draw yet: an empty frame
        (x0, x1, y0, y1) = (0, 1, 1e-3, 1.0);
    }
    let (x1, y0, y1) = (x1.max(x0 + 1), y0 / 1.5, y1 * 1.5);
    let mut buf = vec![255u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        let mut chart = ChartBuilder::on(&root)
            .caption("training losses", ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(76)
            .build_cartesian_2d(x0 as f64..x1 as f64, (y0..y1).log_scale())
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc("loss (log scale)")
            .label_style(("sans-serif", 14))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_error)?;
        for (i, (_, s)) in series.iter().enumerate() {
            let faint = Palette99::pick(i).mix(0.18);
            chart
                .draw_series(LineSeries::new(s.iter().map(|&(x, y)| (x as f64, y)), faint.stroke_width(1)))
                .map_err(plot_error)?;
        }
        for (i, (name, s)) in series.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    moving_mean(s).into_iter().map(|(x, y)| (x as f64, y)),
                    colour.stroke_width(2),
                ))
                .map_err(plot_error)?
                .label(if s.is_empty() { format!("{name} (no value > 0)") } else { name.to_string() })
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(3)));
        }
        if !series.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font(("sans-serif", 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(plot_error)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(Image { width: WIDTH as usize, height: HEIGHT as usize, channels: Channels::Rgb, data: buf })
}

/// The mean over a centred window of about a fiftieth of the series (at least 1 point).
fn moving_mean(s: &[(usize, f64)]) -> Vec<(usize, f64)> {
    let half = s.len() / 100;
    let mut prefix = vec![0.0];
    for &(_, v) in s {
        prefix.push(prefix.last().unwrap_or(&0.0) + v);
    }
    (0..s.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(s.len()));
            (s[i].0, (prefix[hi] - prefix[lo]) / (hi - lo) as f64)
        })
        .collect()
}

fn plot_error<E: std::fmt::Display>(e: E) -> Error {
    Error::InvalidArgument(format!("cannot draw the loss plot: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn plot_has_one_colour_per_series_and_takes_maps_or_slices() {
        let mut s: BTreeMap<String, Vec<(usize, f64)>> = BTreeMap::new();
        s.insert("fit".into(), (0..200).map(|i| (i, 1.0 / (1.0 + i as f64))).collect());
        s.insert("svd".into(), (0..200).map(|i| (i, 1e-4 * (1.0 + (i as f64 * 0.1).sin().abs()))).collect());
        s.insert("zero".into(), vec![(0, 0.0), (1, f64::NAN)]);
        let img = draw(&s.iter().map(|(n, v)| (n.as_str(), v.clone())).collect::<Vec<_>>()).unwrap();
        let count = |c: RGBColor| img.data.chunks_exact(3).filter(|p| p == &[c.0, c.1, c.2]).count();
        // both lines and their legend entries are drawn in their own colours
        assert!(count(Palette99::pick(0).to_rgba().rgb().into_rgb()) > 300);
        assert!(count(Palette99::pick(1).to_rgba().rgb().into_rgb()) > 300);
        // text is drawn (dark anti-aliased pixels beyond the axes)
        assert!(img.data.chunks_exact(3).filter(|p| p[0] < 60 && p[1] < 60 && p[2] < 60).count() > 2000);
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/render");
        std::fs::create_dir_all(&dir).unwrap();
        plot_losses(&dir.join("losses.png"), &s).unwrap();
        let slice: Vec<(String, Vec<(usize, f64)>)> = s.into_iter().collect();
        plot_losses(&dir.join("losses_slice.png"), slice.iter().map(|(n, v)| (n, v))).unwrap();
        // nothing logged yet: an empty frame, not an error
        plot_losses(&dir.join("losses_empty.png"), &BTreeMap::<String, Vec<(usize, f64)>>::new()).unwrap();
    }

    #[test]
    fn the_moving_mean_smooths_over_a_centred_window() {
        let alternating: Vec<(usize, f64)> = (0..1000).map(|i| (i, if i % 2 == 0 { 1.0 } else { 3.0 })).collect();
        let smooth = moving_mean(&alternating);
        assert_eq!(smooth.len(), 1000);
        assert_eq!(smooth[500].0, 500);
        // a window of 21 points: 11 of one value and 10 of the other
        assert!(smooth[10..990].iter().all(|&(_, v)| (v - 2.0).abs() <= 1.0 / 21.0 + 1e-12));
        assert_eq!(moving_mean(&[(3, 5.0)]), vec![(3, 5.0)]);
    }

    use std::path::PathBuf;

    trait IntoRgb {
        fn into_rgb(self) -> RGBColor;
    }
    impl IntoRgb for (u8, u8, u8) {
        fn into_rgb(self) -> RGBColor {
            RGBColor(self.0, self.1, self.2)
        }
    }
}
