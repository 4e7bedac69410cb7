//! Charts as SVG, drawn with plotters: `ivntr run`'s success per seed.

use plotters::prelude::*;

/// Train and test success per seed, as grouped bars with their values on top and the legend
/// above the 100% line: `bars` holds (label, train %, test %) in the order to draw.
pub fn success_chart(title: &str, bars: &[(String, f64, f64)]) -> Result<String, String> {
    let n = bars.len().max(1);
    let mut svg = String::new();
    {
        let width = 160 + 90 * n as u32;
        let root = SVGBackend::with_string(&mut svg, (width, 280)).into_drawing_area();
        let fail = |e: DrawingAreaErrorKind<_>| format!("cannot draw the chart: {e}");
        root.fill(&WHITE).map_err(fail)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 14))
            .margin(12)
            .x_label_area_size(24)
            .y_label_area_size(36)
            .build_cartesian_2d(0f64..n as f64, 0f64..130f64)
            .map_err(fail)?;
        let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&|x| {
                // Label each group at its centre (x = i + 0.5), nowhere else.
                let i = (x - 0.5).round();
                if (x - 0.5 - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_labels(14)
            .y_label_formatter(&|v| {
                // Up to 100: the space above is the legend's.
                if *v <= 100.0 {
                    format!("{v:.0}")
                } else {
                    String::new()
                }
            })
            .y_desc("success %")
            .draw()
            .map_err(fail)?;
        let (train, test) = (RGBColor(0x4c, 0x78, 0xa8), RGBColor(0xf5, 0x85, 0x18));
        for (k, (name, colour)) in [("train", train), ("test", test)].into_iter().enumerate() {
            let value = |b: &(String, f64, f64)| if k == 0 { b.1 } else { b.2 };
            let left = |i: usize| i as f64 + 0.1 + 0.42 * k as f64;
            chart
                .draw_series(bars.iter().enumerate().map(|(i, b)| {
                    Rectangle::new(
                        [(left(i), 0.0), (left(i) + 0.38, value(b))],
                        colour.filled(),
                    )
                }))
                .map_err(fail)?
                .label(name)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
            chart
                .draw_series(bars.iter().enumerate().map(|(i, b)| {
                    Text::new(
                        format!("{:.0}", value(b)),
                        (left(i) + 0.05, value(b) + 7.0),
                        ("sans-serif", 11),
                    )
                }))
                .map_err(fail)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(fail)?;
        root.present().map_err(fail)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_has_every_label_and_value() {
        let svg = success_chart(
            "demo: success per seed (%)",
            &[("seed 5".into(), 100.0, 38.0), ("seed 6".into(), 96.0, 0.0)],
        )
        .unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        let flat = svg.replace('\n', "");
        for text in [
            "demo: success per seed (%)",
            "seed 5",
            "seed 6",
            "38",
            "96",
            "train",
            "test",
        ] {
            assert!(flat.contains(&format!(">{text}<")), "{text} missing");
        }
    }
}
