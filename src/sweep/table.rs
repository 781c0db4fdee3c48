//! The results table of a sweep: one row per wheel per run, written as CSV
//! (RFC 4180: comma-separated, a field with a comma, quote or newline
//! quoted, empty for no value) and as Parquet (the crate's low-level
//! column writer, no arrow: one row group, plain encoding, uncompressed;
//! numbers as DOUBLE or INT64, text as UTF-8 BYTE_ARRAY, missing values as
//! nulls), which pandas, Polars and pyarrow read directly.

use super::execute::WheelRow;
use parquet::basic::{ConvertedType, Repetition, Type as Physical};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::fmt::Write as _;
use std::sync::Arc;

/// A value of a result column.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Cell {
    Number(f64),
    Text(String),
}

impl Cell {
    pub(super) fn of(value: &toml::Value) -> Self {
        match value {
            toml::Value::Float(f) => Cell::Number(*f),
            toml::Value::Integer(i) => Cell::Number(*i as f64),
            toml::Value::String(s) => Cell::Text(s.clone()),
            other => Cell::Text(other.to_string()),
        }
    }

    pub fn number(&self) -> Option<f64> {
        match self {
            Cell::Number(x) => Some(*x),
            Cell::Text(_) => None,
        }
    }

    pub fn text(&self) -> String {
        match self {
            Cell::Number(x) => format!("{x}"),
            Cell::Text(s) => s.clone(),
        }
    }

    /// The value to show in a table: numbers to 6 significant digits.
    pub fn short(&self) -> String {
        match self {
            Cell::Number(x) if *x != 0.0 && !(1e-3..1e6).contains(&x.abs()) => format!("{x:.5e}"),
            Cell::Number(x) => {
                let digits = (5 - x.abs().log10().floor().max(0.0) as usize).min(5);
                let s = format!("{x:.digits$}");
                if s.contains('.') {
                    s.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    s
                }
            }
            Cell::Text(s) => s.clone(),
        }
    }
}

/// One row: the run, its dimension values and speed, and a wheel.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub run_id: String,
    pub run: usize,
    pub values: Vec<Cell>,
    pub speed_km_h: f64,
    pub wheel: WheelRow,
}

/// The results table.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The dimension columns, and whether each is numeric.
    pub dimensions: Vec<(String, bool)>,
    pub rows: Vec<Row>,
}

/// A column's values, for the writers.
enum Column {
    Text(Vec<String>),
    Integer(Vec<i64>),
    Count(Vec<Option<i64>>),
    Number(Vec<Option<f64>>),
    Flag(Vec<bool>),
}

/// How a column of the results' own reads a row.
#[derive(Clone, Copy)]
enum Field {
    Text(fn(&Row) -> String),
    Integer(fn(&Row) -> i64),
    Count(fn(&Row) -> Option<i64>),
    Number(fn(&Row) -> Option<f64>),
    Flag(fn(&Row) -> bool),
}

impl Field {
    fn column(self, rows: &[Row]) -> Column {
        match self {
            Field::Text(f) => Column::Text(rows.iter().map(f).collect()),
            Field::Integer(f) => Column::Integer(rows.iter().map(f).collect()),
            Field::Count(f) => Column::Count(rows.iter().map(f).collect()),
            Field::Number(f) => Column::Number(rows.iter().map(f).collect()),
            Field::Flag(f) => Column::Flag(rows.iter().map(f).collect()),
        }
    }
}

/// The results' columns before the dimensions': the run.
const RUN_COLUMNS: [(&str, Field); 2] = [
    ("run_id", Field::Text(|r| r.run_id.clone())),
    ("run", Field::Integer(|r| r.run as i64)),
];

/// The results' columns after the dimensions': the speed and the wheel's
/// [`WheelRow`].
const WHEEL_COLUMNS: [(&str, Field); 19] = [
    ("speed_km_h", Field::Number(|r| Some(r.speed_km_h))),
    ("car", Field::Integer(|r| r.wheel.car as i64)),
    ("truck", Field::Integer(|r| r.wheel.truck as i64)),
    ("axle", Field::Integer(|r| r.wheel.axle as i64)),
    ("side", Field::Text(|r| r.wheel.side.clone())),
    ("tread", Field::Text(|r| r.wheel.tread.clone())),
    ("static_load_n", Field::Number(|r| r.wheel.static_load_n)),
    ("true_peak_n", Field::Number(|r| r.wheel.true_peak_n)),
    (
        "true_peak_windows_n",
        Field::Number(|r| r.wheel.true_peak_windows_n),
    ),
    ("detected", Field::Flag(|r| r.wheel.detected)),
    ("matched", Field::Flag(|r| r.wheel.matched)),
    ("average_n", Field::Number(|r| r.wheel.average_n)),
    ("maximum_n", Field::Number(|r| r.wheel.maximum_n)),
    ("dynamic_n", Field::Number(|r| r.wheel.dynamic_n)),
    ("ratio", Field::Number(|r| r.wheel.ratio)),
    ("acceleration_m_s2", Field::Number(|r| r.wheel.acceleration_m_s2)),
    ("cribs", Field::Count(|r| r.wheel.cribs.map(|c| c as i64))),
    ("coverage", Field::Number(|r| r.wheel.coverage)),
    ("alarms", Field::Text(|r| r.wheel.alarms.clone())),
];

/// The names a dimension may not take: the results' own columns, and
/// `draw` (a run record's).
pub fn reserved_names() -> impl Iterator<Item = &'static str> {
    RUN_COLUMNS
        .iter()
        .chain(&WHEEL_COLUMNS)
        .map(|(name, _)| *name)
        .chain(["draw"])
}

impl Table {
    /// Every column with its name, in the table's order.
    fn columns(&self) -> Vec<(String, Column)> {
        let own = |list: &[(&str, Field)]| -> Vec<(String, Column)> {
            list.iter()
                .map(|(name, f)| (name.to_string(), f.column(&self.rows)))
                .collect()
        };
        let mut out = own(&RUN_COLUMNS);
        for (k, (name, numeric)) in self.dimensions.iter().enumerate() {
            let r = &self.rows;
            let column = if *numeric {
                Column::Number(r.iter().map(|row| row.values[k].number()).collect())
            } else {
                Column::Text(r.iter().map(|row| row.values[k].text()).collect())
            };
            out.push((name.clone(), column));
        }
        out.extend(own(&WHEEL_COLUMNS));
        out
    }

    /// The table as CSV.
    pub fn csv(&self) -> String {
        let columns = self.columns();
        let mut out = String::new();
        let names: Vec<String> = columns.iter().map(|(n, _)| quote(n)).collect();
        out.push_str(&names.join(","));
        out.push('\n');
        for i in 0..self.rows.len() {
            for (k, (_, c)) in columns.iter().enumerate() {
                if k > 0 {
                    out.push(',');
                }
                match c {
                    Column::Text(v) => out.push_str(&quote(&v[i])),
                    Column::Integer(v) => {
                        let _ = write!(out, "{}", v[i]);
                    }
                    Column::Number(v) => {
                        if let Some(x) = v[i] {
                            let _ = write!(out, "{x:?}");
                        }
                    }
                    Column::Count(v) => {
                        if let Some(x) = v[i] {
                            let _ = write!(out, "{x}");
                        }
                    }
                    Column::Flag(v) => out.push_str(if v[i] { "true" } else { "false" }),
                }
            }
            out.push('\n');
        }
        out
    }

    /// The table as a Parquet file.
    pub fn parquet(&self) -> Result<Vec<u8>, parquet::errors::ParquetError> {
        let columns = self.columns();
        let fields = columns
            .iter()
            .map(|(name, c)| {
                let (physical, repetition, converted) = match c {
                    Column::Text(_) => (Physical::BYTE_ARRAY, Repetition::REQUIRED, ConvertedType::UTF8),
                    Column::Integer(_) => (Physical::INT64, Repetition::REQUIRED, ConvertedType::NONE),
                    Column::Number(_) => (Physical::DOUBLE, Repetition::OPTIONAL, ConvertedType::NONE),
                    Column::Count(_) => (Physical::INT64, Repetition::OPTIONAL, ConvertedType::NONE),
                    Column::Flag(_) => (Physical::BOOLEAN, Repetition::REQUIRED, ConvertedType::NONE),
                };
                Type::primitive_type_builder(name, physical)
                    .with_repetition(repetition)
                    .with_converted_type(converted)
                    .build()
                    .map(Arc::new)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let schema = Arc::new(Type::group_type_builder("results").with_fields(fields).build()?);
        let properties = Arc::new(
            WriterProperties::builder()
                .set_created_by(format!("wildtwin {}", env!("CARGO_PKG_VERSION")))
                .build(),
        );
        let mut bytes = Vec::new();
        let mut writer = SerializedFileWriter::new(&mut bytes, schema, properties)?;
        let mut group = writer.next_row_group()?;
        for (_, c) in &columns {
            let mut column = group
                .next_column()?
                .expect("a writer for every column of the schema");
            match c {
                Column::Text(v) => {
                    let values: Vec<ByteArray> = v.iter().map(|s| ByteArray::from(s.as_str())).collect();
                    column.typed::<ByteArrayType>().write_batch(&values, None, None)?;
                }
                Column::Integer(v) => {
                    column.typed::<Int64Type>().write_batch(v, None, None)?;
                }
                Column::Number(v) => {
                    let present: Vec<f64> = v.iter().flatten().copied().collect();
                    let levels: Vec<i16> = v.iter().map(|x| i16::from(x.is_some())).collect();
                    column
                        .typed::<DoubleType>()
                        .write_batch(&present, Some(&levels), None)?;
                }
                Column::Count(v) => {
                    let present: Vec<i64> = v.iter().flatten().copied().collect();
                    let levels: Vec<i16> = v.iter().map(|x| i16::from(x.is_some())).collect();
                    column
                        .typed::<Int64Type>()
                        .write_batch(&present, Some(&levels), None)?;
                }
                Column::Flag(v) => {
                    column.typed::<BoolType>().write_batch(v, None, None)?;
                }
            }
            column.close()?;
        }
        group.close()?;
        writer.close()?;
        Ok(bytes)
    }
}

/// A CSV field, quoted when it must be.
fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Parse CSV text (as [`Table::csv`] writes it) into its header and rows.
pub fn parse_csv(text: &str) -> Result<(Vec<String>, Vec<Vec<String>>), String> {
    let mut records = Vec::new();
    let mut field = String::new();
    let mut record = Vec::new();
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    let mut line = 1;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => {
                if c == '\n' {
                    line += 1;
                }
                field.push(c);
            }
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => record.push(std::mem::take(&mut field)),
            (false, '\r') => {}
            (false, '\n') => {
                record.push(std::mem::take(&mut field));
                records.push(std::mem::take(&mut record));
                line += 1;
            }
            (false, c) => field.push(c),
        }
    }
    if quoted {
        return Err(format!("line {line}: a quoted field is not closed"));
    }
    if !field.is_empty() || !record.is_empty() {
        record.push(field);
        records.push(record);
    }
    let mut it = records.into_iter();
    let header = it.next().ok_or("is empty: no header")?;
    let rows: Vec<Vec<String>> = it.collect();
    for (i, r) in rows.iter().enumerate() {
        if r.len() != header.len() {
            return Err(format!(
                "line {}: {} fields, the header has {}",
                i + 2,
                r.len(),
                header.len()
            ));
        }
    }
    Ok((header, rows))
}
