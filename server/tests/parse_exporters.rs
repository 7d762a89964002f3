//! Captures written by desktop exporters (issue 13): pandas `to_csv()`, numpy
//! `savetxt`, C `printf`, spreadsheets with a decimal comma. Every row is a
//! sample, every value is what `str::parse::<f64>` makes of its text, and
//! nothing is rejected without being counted by reason.

mod support;

use std::collections::BTreeMap;

use proptest::prelude::*;
use server::ingest::parse::{
    DecimalSeparator, FieldSeparator, Format, ParseOptions, ParsedCapture, RejectReason,
    parse_bytes,
};
use support::printed_floats::{all_printings, c_g, python_repr};

fn parse(text: &str) -> ParsedCapture {
    parse_bytes(text.as_bytes(), ParseOptions::default())
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// `str::parse` of a field as the parser must read it: unquoted, trimmed, comma → point.
fn std_value(field: &str) -> f64 {
    field
        .trim()
        .trim_matches('"')
        .trim()
        .replace(',', ".")
        .parse()
        .unwrap_or_else(|e| panic!("{field:?}: {e}"))
}

#[test]
fn pandas_default_to_csv_loses_no_row() {
    // `df.to_csv()` of an hour at 1 kHz: the unnamed index first, Python repr values.
    let mut text = String::from(",t_s,x_m_s2,y_m_s2,z_m_s2\n");
    let rows = [
        ["0.0", "-8.71113e-05", "0.0123", "9.81"],
        ["0.001", "1.2246468e-16", "-0.5", "9.80665"],
        ["0.002", "0.30000000000000004", "3.0e-05", "9.7"],
        ["0.003", "1e-05", "-2.5e-07", "9.81"],
    ];
    for i in 0..400 {
        let row = rows[i % rows.len()];
        let t = python_repr(i as f64 / 1000.0);
        text += &format!("{i},{t},{},{},{}\n", row[1], row[2], row[3]);
    }
    let capture = parse(&text);
    assert_eq!(capture.format, Some(Format::Csv));
    assert_eq!(capture.field_separator, Some(FieldSeparator::Comma));
    assert_eq!(capture.decimal_separator, DecimalSeparator::Point);
    assert_eq!(capture.accepted, 400, "{:?}", capture.rejected_by_reason);
    assert_eq!(
        capture.rejected_by_reason,
        BTreeMap::from([(RejectReason::CsvHeader, 1)])
    );
    let x: Vec<f64> = (0..400).map(|i| std_value(rows[i % 4][1])).collect();
    assert_eq!(bits(&capture.samples.x_m_s2), bits(&x));
    let y: Vec<f64> = (0..400).map(|i| std_value(rows[i % 4][2])).collect();
    assert_eq!(bits(&capture.samples.y_m_s2), bits(&y));
    // The index column is not the time: t_s is, in seconds at 1 kHz.
    assert!((capture.sample_rate_hz.unwrap() - 1000.0).abs() < 1e-6);
    // 1.2246468e-16 and 0.30000000000000004 sit on no 12-decimal grid; the
    // quantum comes from the others (-8.71113e-05: 10 decimals).
    assert_eq!(capture.off_grid_values, 200);
    assert_eq!(capture.quantum_m_s2, 1e-10);
}

#[test]
fn pandas_csv_read_back_and_written_again() {
    // `pd.read_csv(f).to_csv()` names the old index `Unnamed: 0` and adds a new one.
    let text = ",Unnamed: 0,t_s,x_m_s2,y_m_s2,z_m_s2\n0,0,0.0,1e-05,0.1,9.81\n1,1,0.001,-8.71113e-05,0.1,9.81\n\
                2,2,0.002,2.5,0.1,9.81\n";
    let capture = parse(text);
    assert_eq!(capture.accepted, 3);
    assert_eq!(capture.samples.x_m_s2, [1e-05, -8.71113e-05, 2.5]);
}

#[test]
fn numpy_savetxt_sines_keep_every_row() {
    // np.savetxt(f, np.c_[t, x, y, z], fmt="%.9g", delimiter=",", header="t_s,x,y,z",
    // comments=""): sin(kπ) prints as 1.2246468e-16 and the like.
    let mut text = String::from("t_s,x_m_s2,y_m_s2,z_m_s2\n");
    let mut expected = Vec::new();
    for i in 0..1000 {
        let t = i as f64 / 1000.0;
        let x = (std::f64::consts::PI * 125.0 * t).sin();
        let printed = c_g(x, 9);
        expected.push(std_value(&printed));
        text += &format!(
            "{},{printed},{},{}\n",
            c_g(t, 9),
            c_g(-x, 9),
            c_g(9.81 + x, 9)
        );
    }
    assert!(
        text.contains("e-16") || text.contains("e-15"),
        "near-zero values"
    );
    let capture = parse(&text);
    assert_eq!(capture.accepted, 1000);
    assert_eq!(capture.rejected_count, 1);
    assert_eq!(bits(&capture.samples.x_m_s2), bits(&expected));
    assert!(capture.quantum_m_s2.is_finite() && capture.quantum_m_s2 >= 1e-12);
}

#[test]
fn decimal_comma_semicolon_spreadsheet() {
    // A Romanian or German Excel "CSV (;)": decimal commas, exponents as 1,5E-03.
    let text = "t_s;x;y;z\r\n0,001;-0,12;9,81;1,5E-03\r\n0,002;\"0,25\";9,8;-2E-04\r\n0,003;0;9,79;1,5E+00\r\n";
    let capture = parse(text);
    assert_eq!(capture.format, Some(Format::Csv));
    assert_eq!(capture.field_separator, Some(FieldSeparator::Semicolon));
    assert_eq!(capture.decimal_separator, DecimalSeparator::Comma);
    assert_eq!(capture.accepted, 3, "{:?}", capture.rejected);
    assert_eq!(capture.samples.x_m_s2, [-0.12, 0.25, 0.0]);
    assert_eq!(capture.samples.y_m_s2, [9.81, 9.8, 9.79]);
    assert_eq!(capture.samples.z_m_s2, [1.5e-3, -2e-4, 1.5]);
    assert!((capture.sample_rate_hz.unwrap() - 1000.0).abs() < 1e-6);
    // A point where the comma is the mark is not a number of this file.
    let mixed = format!("{text}0,004;0.5;9,8;0\r\n");
    let capture = parse(&mixed);
    assert_eq!(capture.accepted, 3);
    assert_eq!(
        capture.rejected_by_reason[&RejectReason::InvalidNumber],
        1,
        "{:?}",
        capture.rejected
    );
}

#[test]
fn decimal_comma_with_tabs_and_quoted_commas() {
    let tabs = "t_s\tx_g\ty_g\tz_g\n0,5\t0,01\t-0,02\t1,00\n1,0\t0,02\t-0,01\t0,99\n";
    let capture = parse(tabs);
    assert_eq!(capture.field_separator, Some(FieldSeparator::Tab));
    assert_eq!(capture.decimal_separator, DecimalSeparator::Comma);
    assert_eq!(capture.accepted, 2);
    // Comma-separated with quoted decimal commas (LibreOffice, German locale, `,` chosen).
    let quoted =
        "t_s,x,y,z\n\"0,5\",\"0,01\",\"-0,02\",\"9,81\"\n\"1,0\",\"0,02\",\"-0,01\",\"9,80\"\n";
    let capture = parse(quoted);
    assert_eq!(capture.field_separator, Some(FieldSeparator::Comma));
    assert_eq!(capture.decimal_separator, DecimalSeparator::Comma);
    assert_eq!(capture.samples.z_m_s2, [9.81, 9.8]);
}

/// Each syntax an exporter writes, through the detector and the CSV grammar.
#[test]
fn every_number_syntax_through_detection() {
    let cases = [
        ("exponent", "1e-5", 1e-5),
        ("upper exponent with sign", "1E+00", 1.0),
        ("negative mantissa and exponent", "-8.7e-05", -8.7e-5),
        ("three-digit exponent (MSVC)", "1.5e-005", 1.5e-5),
        ("leading plus", "+2.5", 2.5),
        ("no integer digits", ".5", 0.5),
        ("no fraction digits", "5.", 5.0),
        ("spaces around", "  1.25 ", 1.25),
        ("double quotes", "\"1.5\"", 1.5),
        ("spaces inside quotes", "\" -1.5 \"", -1.5),
        (
            "seventeen digits",
            "0.30000000000000004",
            0.30000000000000004,
        ),
    ];
    for (what, field, value) in cases {
        let text: String = std::iter::once("t_s,x,y,z\n".to_string())
            .chain((0..5).map(|i| format!("{i}.0,{field},0.5,9.81\n")))
            .collect();
        let capture = parse(&text);
        assert_eq!(capture.format, Some(Format::Csv), "{what}");
        assert_eq!(capture.accepted, 5, "{what}: {:?}", capture.rejected);
        assert_eq!(capture.samples.x_m_s2[0], value, "{what}");
        // Without a header the headerless logger line and the plotter see it too.
        let plotter: String = (0..5)
            .map(|_| format!("x:{},y:0.5,z:9.81\n", field.trim()))
            .collect();
        if !field.contains(['"', ' ']) {
            let capture = parse(&plotter);
            assert_eq!(capture.format, Some(Format::SerialPlotter), "{what}");
            assert_eq!(capture.accepted, 5, "{what}: {:?}", capture.rejected);
            assert_eq!(capture.samples.x_m_s2[0], value, "{what}");
        }
    }
}

#[test]
fn non_finite_values_are_rejected_per_line_and_counted() {
    let text = "t_s,x,y,z\n0.0,1.0,2.0,9.8\n0.1,nan,2.0,9.8\n0.2,inf,2.0,9.8\n0.3,1.0,-inf,9.8\n\
                0.4,ovf,2.0,9.8\n0.5,1e999,2.0,9.8\n0.6,NaN,2.0,9.8\n0.7,abc,2.0,9.8\n0.8,1.0,2.0,9.8\n";
    let capture = parse(text);
    assert_eq!(capture.accepted, 2);
    assert_eq!(
        capture.rejected_by_reason,
        BTreeMap::from([
            (RejectReason::CsvHeader, 1),
            (RejectReason::InvalidNumber, 1),
            (RejectReason::NonFiniteValue, 6),
        ])
    );
    let json = serde_json::to_value(&capture).unwrap();
    assert_eq!(json["rejected_by_reason"]["non_finite_value"], 6);
    assert_eq!(json["decimal_separator"], "point");
    assert_eq!(json["field_separator"], "comma");
}

#[test]
fn counts_go_on_past_the_listed_lines() {
    let mut text = String::from("t_s,x,y,z\n");
    for i in 0..100_050 {
        text += &format!("{i}.0,bad,2.0,9.8\n");
    }
    text += "1e6,1.0,2.0,9.8\n";
    let capture = parse(&text);
    assert_eq!(
        capture.rejected.len(),
        server::ingest::parse::MAX_LISTED_LINES
    );
    assert_eq!(
        capture.rejected_by_reason[&RejectReason::InvalidNumber],
        100_050
    );
    assert_eq!(
        capture.rejected_by_reason.values().sum::<u64>(),
        capture.rejected_count
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// Any acceleration a capture can hold, printed by Rust, C and Python, reads
    /// back bit for bit as `str::parse::<f64>` reads the same text.
    #[test]
    fn printed_accelerations_read_back_exactly(
        raw in prop_oneof![
            -160.0f64..160.0,
            (-1e-3f64..1e-3),
            (-30i32..2).prop_flat_map(|e| (-9.99f64..9.99).prop_map(move |m| m * 10f64.powi(e))),
        ],
        index in any::<bool>(),
    ) {
        let printings = all_printings(raw);
        let mut text = String::from(if index { ",t_s,x_m_s2,y_m_s2,z_m_s2\n" } else { "t_s,x_m_s2,y_m_s2,z_m_s2\n" });
        for (i, printed) in printings.iter().enumerate() {
            if index {
                text += &format!("{i},");
            }
            text += &format!("{}.0,{printed},{printed},{printed}\n", i);
        }
        let capture = parse(&text);
        prop_assert_eq!(capture.accepted, printings.len(), "{:?}", capture.rejected);
        let expected: Vec<f64> = printings.iter().map(|p| p.parse::<f64>().unwrap()).collect();
        prop_assert_eq!(bits(&capture.samples.x_m_s2), bits(&expected));
        prop_assert_eq!(bits(&capture.samples.z_m_s2), bits(&expected));
        prop_assert!(capture.quantum_m_s2.is_finite() && capture.quantum_m_s2 >= 1e-12);
    }
}
