//! Low-level ULog reading: the record framing check (before `px4-ulog` sees the bytes), the
//! topics and fields looked for, and the collection of their samples from the data records with
//! bounds-checked reads.

use super::{HEADER_LEN, ULOG_MAGIC, input_error};
use crate::{Error, Result};
use px4_ulog::stream_parser::model::FlattenedFieldType;
use px4_ulog::stream_parser::{DataMessage, LogParser};
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

/// Checks the record framing and returns the byte ranges to feed the parser: the primary
/// section (from byte 0, header included) and any appended-data sections.
fn sections(bytes: &[u8], source: &Path) -> Result<Vec<Range<usize>>> {
    let len = bytes.len();
    if len < HEADER_LEN {
        let reason = if len > 0 && ULOG_MAGIC.starts_with(&bytes[..len.min(ULOG_MAGIC.len())]) {
            format!("truncated ULog file: {len} bytes, shorter than the {HEADER_LEN}-byte header")
        } else {
            format!("not a ULog file: {len} bytes, shorter than the {HEADER_LEN}-byte ULog header")
        };
        return Err(input_error(source, reason));
    }
    if bytes[..ULOG_MAGIC.len()] != ULOG_MAGIC {
        return Err(input_error(
            source,
            "not a ULog file: it does not start with the ULog magic bytes `ULog` 01 12 35".into(),
        ));
    }
    let malformed = |reason: String| input_error(source, format!("malformed ULog file: {reason}"));
    // Appended-data offsets from a flag-bits record right after the header.
    let mut offsets = Vec::new();
    if let Some(&[lo, hi, b'B']) = bytes.get(HEADER_LEN..HEADER_LEN + 3) {
        let size = usize::from(u16::from_le_bytes([lo, hi]));
        let payload = bytes.get(HEADER_LEN + 3..HEADER_LEN + 3 + size);
        if let Some(p) = payload.filter(|p| p.len() >= 40 && p[8] & 1 != 0) {
            offsets.extend(
                (0..3)
                    .filter_map(|k| read_u64(p, 16 + 8 * k))
                    .filter(|&o| o != 0),
            );
        }
    }
    let mut bounds = vec![0usize];
    for o in offsets {
        let o = usize::try_from(o).unwrap_or(usize::MAX);
        let prev = bounds.last().copied().unwrap_or(0).max(HEADER_LEN);
        if o <= prev || o > len {
            return Err(malformed(format!(
                "appended-data offset {o} outside the file ({len} bytes) or out of order"
            )));
        }
        bounds.push(o);
    }
    bounds.push(len);
    let n_sections = bounds.len() - 1;
    let mut out = Vec::with_capacity(n_sections);
    for s in 0..n_sections {
        let (start, end) = (bounds[s], bounds[s + 1]);
        let last = s + 1 == n_sections;
        let mut p = if s == 0 { HEADER_LEN } else { start };
        while p < end {
            let Some(&[lo, hi, ty]) = bytes.get(p..p + 3).filter(|_| p + 3 <= end) else {
                if last {
                    return Err(truncated(source, p, None, len));
                }
                break; // a cut record before appended data: dropped, as PX4 does
            };
            let size = usize::from(u16::from_le_bytes([lo, hi]));
            let rec_end = p + 3 + size;
            if rec_end > end {
                if last {
                    return Err(truncated(source, p, Some((ty, size)), len));
                }
                break;
            }
            let payload = &bytes[p + 3..rec_end];
            match ty {
                b'P' => {
                    let key_len = payload.first().map(|&k| usize::from(k));
                    if key_len.is_none_or(|k| 1 + k > payload.len()) {
                        return Err(malformed(format!(
                            "parameter record at byte {p}: its key runs past its {size}-byte payload"
                        )));
                    }
                }
                b'A' if size < 3 => {
                    return Err(malformed(format!(
                        "subscription record at byte {p}: {size} bytes, under the 3 of its header"
                    )));
                }
                _ => {}
            }
            p = rec_end;
        }
        out.push(start..end);
    }
    Ok(out)
}

fn truncated(source: &Path, at: usize, rec: Option<(u8, usize)>, len: usize) -> Error {
    let what = match rec {
        Some((ty, size)) => format!(
            "the record at byte {at} (type {}, {size} bytes of payload) runs past the end of the file ({len} bytes)",
            if ty.is_ascii_graphic() {
                format!("'{}'", ty as char)
            } else {
                format!("0x{ty:02x}")
            }
        ),
        None => format!("the file ({len} bytes) ends inside the record header at byte {at}"),
    };
    input_error(source, format!("truncated ULog file: {what}"))
}

/// The topics read, with the fields looked for in each (by preference).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum Topic {
    AirspeedValidated,
    Airspeed,
    LocalPosition,
    GpsPosition,
    SensorGps,
    GlobalPosition,
    AirData,
    Battery,
    Status,
    LandDetected,
}

impl Topic {
    const ALL: [Topic; 10] = [
        Topic::AirspeedValidated,
        Topic::Airspeed,
        Topic::LocalPosition,
        Topic::GpsPosition,
        Topic::SensorGps,
        Topic::GlobalPosition,
        Topic::AirData,
        Topic::Battery,
        Topic::Status,
        Topic::LandDetected,
    ];

    pub(super) fn name(self) -> &'static str {
        match self {
            Topic::AirspeedValidated => "airspeed_validated",
            Topic::Airspeed => "airspeed",
            Topic::LocalPosition => "vehicle_local_position",
            Topic::GpsPosition => "vehicle_gps_position",
            Topic::SensorGps => "sensor_gps",
            Topic::GlobalPosition => "vehicle_global_position",
            Topic::AirData => "vehicle_air_data",
            Topic::Battery => "battery_status",
            Topic::Status => "vehicle_status",
            Topic::LandDetected => "vehicle_land_detected",
        }
    }

    pub(super) fn fields(self) -> &'static [&'static str] {
        match self {
            Topic::AirspeedValidated => &["true_airspeed_m_s", "calibrated_airspeed_m_s"],
            Topic::Airspeed => &["true_airspeed_m_s", "indicated_airspeed_m_s"],
            Topic::LocalPosition => &["vx", "vy", "vz", "z"],
            Topic::GpsPosition | Topic::SensorGps => &["vel_m_s"],
            Topic::GlobalPosition => &["alt"],
            Topic::AirData => &["baro_alt_meter"],
            Topic::Battery => &[
                "voltage_v",
                "voltage_filtered_v",
                "current_a",
                "current_filtered_a",
            ],
            Topic::Status => &["arming_state"],
            Topic::LandDetected => &["landed"],
        }
    }

    fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// Samples of one topic instance: for each field of [`Topic::fields`], whether the format has
/// it and its values (NaN where absent).
#[derive(Debug, Default)]
pub(super) struct RawTopic {
    pub(super) present: Vec<bool>,
    pub(super) t_s: Vec<f64>,
    pub(super) cols: Vec<Vec<f64>>,
}

/// How to decode the data records of one subscription.
struct Plan {
    topic: Topic,
    multi_id: u8,
    timestamp_offset: usize,
    fields: Vec<Option<(FlattenedFieldType, usize)>>,
}

#[derive(Default)]
struct Collector {
    plans: Vec<Option<Option<Plan>>>,
    topics: HashMap<(Topic, u8), RawTopic>,
}

impl Collector {
    fn add(&mut self, m: &DataMessage) {
        let id = usize::from(m.msg_id);
        if id >= self.plans.len() {
            self.plans.resize_with(id + 1, || None);
        }
        let plan = self.plans[id].get_or_insert_with(|| make_plan(m));
        let Some(plan) = plan.as_ref() else {
            return;
        };
        let Some(ts) = read_u64(m.data, plan.timestamp_offset) else {
            return;
        };
        if ts == 0 {
            return;
        }
        let raw = self
            .topics
            .entry((plan.topic, plan.multi_id))
            .or_insert_with(|| RawTopic {
                present: plan.fields.iter().map(Option::is_some).collect(),
                t_s: Vec::new(),
                cols: vec![Vec::new(); plan.fields.len()],
            });
        raw.t_s.push(ts as f64 * 1e-6);
        for (col, f) in raw.cols.iter_mut().zip(&plan.fields) {
            let v = f
                .as_ref()
                .and_then(|(ty, off)| read_value(m.data, ty, *off))
                .unwrap_or(f64::NAN);
            col.push(v);
        }
    }
}

fn make_plan(m: &DataMessage) -> Option<Plan> {
    let format = m.flattened_format;
    let topic = Topic::from_name(format.message_name())?;
    let timestamp_offset = usize::from(format.timestamp_field.as_ref()?.offset);
    let fields = topic
        .fields()
        .iter()
        .map(|name| {
            format
                .field_iter()
                .find(|f| f.flattened_field_name == *name)
                .map(|f| (f.field_type.clone(), usize::from(f.offset)))
        })
        .collect();
    Some(Plan {
        topic,
        multi_id: m.multi_id.value(),
        timestamp_offset,
        fields,
    })
}

fn read_bytes<const N: usize>(data: &[u8], off: usize) -> Option<[u8; N]> {
    data.get(off..off.checked_add(N)?)?.try_into().ok()
}

fn read_u64(data: &[u8], off: usize) -> Option<u64> {
    read_bytes::<8>(data, off).map(u64::from_le_bytes)
}

fn read_value(data: &[u8], ty: &FlattenedFieldType, off: usize) -> Option<f64> {
    use FlattenedFieldType as T;
    Some(match ty {
        T::Int8 => f64::from(i8::from_le_bytes(read_bytes(data, off)?)),
        T::UInt8 | T::Char => f64::from(u8::from_le_bytes(read_bytes(data, off)?)),
        T::Bool => f64::from(u8::from(read_bytes::<1>(data, off)?[0] != 0)),
        T::Int16 => f64::from(i16::from_le_bytes(read_bytes(data, off)?)),
        T::UInt16 => f64::from(u16::from_le_bytes(read_bytes(data, off)?)),
        T::Int32 => f64::from(i32::from_le_bytes(read_bytes(data, off)?)),
        T::UInt32 => f64::from(u32::from_le_bytes(read_bytes(data, off)?)),
        T::Int64 => i64::from_le_bytes(read_bytes(data, off)?) as f64,
        T::UInt64 => u64::from_le_bytes(read_bytes(data, off)?) as f64,
        T::Float => f64::from(f32::from_le_bytes(read_bytes(data, off)?)),
        T::Double => f64::from_le_bytes(read_bytes(data, off)?),
    })
}

pub(super) fn parse_topics(bytes: &[u8], source: &Path) -> Result<HashMap<(Topic, u8), RawTopic>> {
    let sections = sections(bytes, source)?;
    let mut collector = Collector::default();
    {
        let mut callback = |m: &DataMessage| collector.add(m);
        let mut parser = LogParser::default();
        parser.set_data_message_callback(&mut callback);
        for (k, s) in sections.iter().enumerate() {
            if k > 0 {
                parser.clear_leftover();
            }
            parser.consume_bytes(&bytes[s.clone()]).map_err(|e| {
                input_error(source, format!("malformed ULog record: {}", e.description))
            })?;
        }
        if parser.has_leftover() {
            return Err(input_error(
                source,
                "truncated ULog file: it ends inside a record".into(),
            ));
        }
    }
    Ok(collector.topics)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::mission::ulog::synthetic::push_record;

    #[test]
    fn framing_refuses_bad_parameter_and_subscription_records() {
        let mut b = ULOG_MAGIC.to_vec();
        b.extend_from_slice(&[1, 0, 0, 0, 0, 0, 0, 0, 0]);
        let mut bad_p = b.clone();
        push_record(&mut bad_p, b'P', &[200, b'x']);
        let e = sections(&bad_p, Path::new("p.ulg"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("parameter record at byte 16"), "{e}");
        let mut bad_a = b.clone();
        push_record(&mut bad_a, b'A', &[0, 1]);
        let e = sections(&bad_a, Path::new("a.ulg"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("subscription record"), "{e}");
        let mut cut = b;
        push_record(&mut cut, b'I', &[0, 1, 2, 3]);
        cut.pop();
        let e = sections(&cut, Path::new("c.ulg")).unwrap_err().to_string();
        assert!(
            e.contains("truncated ULog file") && e.contains("type 'I'"),
            "{e}"
        );
    }
}
