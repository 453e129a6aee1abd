//! Hand-built byte sequences per the spec, one or more per message type.

use super::*;

/// Builds a ULog file message by message.
struct Bytes(Vec<u8>);

impl Bytes {
    /// Header: magic, version 1, start timestamp.
    fn new(start: u64) -> Self {
        let mut b = MAGIC.to_vec();
        b.push(1);
        b.extend_from_slice(&start.to_le_bytes());
        Self(b)
    }

    fn msg(mut self, msg_type: u8, body: &[u8]) -> Self {
        self.0.extend_from_slice(&u16::try_from(body.len()).unwrap().to_le_bytes());
        self.0.push(msg_type);
        self.0.extend_from_slice(body);
        self
    }

    fn flags(self, incompat0: u8, offsets: [u64; 3]) -> Self {
        let mut body = vec![0u8; 8];
        body.push(incompat0);
        body.extend_from_slice(&[0u8; 7]);
        for o in offsets {
            body.extend_from_slice(&o.to_le_bytes());
        }
        self.msg(b'B', &body)
    }

    fn format(self, text: &str) -> Self {
        self.msg(b'F', text.as_bytes())
    }

    fn key_value(prefix: &[u8], key: &str, value: &[u8]) -> Vec<u8> {
        let mut body = prefix.to_vec();
        body.push(u8::try_from(key.len()).unwrap());
        body.extend_from_slice(key.as_bytes());
        body.extend_from_slice(value);
        body
    }

    fn info(self, key: &str, value: &[u8]) -> Self {
        let body = Self::key_value(&[], key, value);
        self.msg(b'I', &body)
    }

    fn param_f32(self, name: &str, v: f32) -> Self {
        let body = Self::key_value(&[], &format!("float {name}"), &v.to_le_bytes());
        self.msg(b'P', &body)
    }

    fn param_i32(self, name: &str, v: i32) -> Self {
        let body = Self::key_value(&[], &format!("int32_t {name}"), &v.to_le_bytes());
        self.msg(b'P', &body)
    }

    fn add(self, multi_id: u8, msg_id: u16, name: &str) -> Self {
        let mut body = vec![multi_id];
        body.extend_from_slice(&msg_id.to_le_bytes());
        body.extend_from_slice(name.as_bytes());
        self.msg(b'A', &body)
    }

    fn data(self, msg_id: u16, record: &[u8]) -> Self {
        let mut body = msg_id.to_le_bytes().to_vec();
        body.extend_from_slice(record);
        self.msg(b'D', &body)
    }

    fn log(self, level: u8, t: u64, text: &str) -> Self {
        let mut body = vec![b'0' + level];
        body.extend_from_slice(&t.to_le_bytes());
        body.extend_from_slice(text.as_bytes());
        self.msg(b'L', &body)
    }
}

/// A record of `pos: uint64_t timestamp; float x; int16_t k; uint8_t[2] _padding0;`.
fn pos_record(t: u64, x: f32, k: i16) -> Vec<u8> {
    let mut r = t.to_le_bytes().to_vec();
    r.extend_from_slice(&x.to_le_bytes());
    r.extend_from_slice(&k.to_le_bytes());
    r.extend_from_slice(&[0, 0]);
    r
}

fn simple_log() -> Bytes {
    Bytes::new(1234)
        .flags(0, [0; 3])
        .format("pos:uint64_t timestamp;float x;int16_t k;uint8_t[2] _padding0;")
        .info("char[9] sys_name", b"autopilot")
        .info("uint32_t ver_hw_subtype", &7u32.to_le_bytes())
        .param_f32("MC_ROLL_P", 6.5)
        .param_i32("SYS_AUTOSTART", 4001)
        .add(0, 3, "pos")
        .data(3, &pos_record(1_000_000, 1.5, -2))
        .log(6, 1_500_000, "Takeoff detected")
        .param_f32("MC_ROLL_P", 7.0)
        .data(3, &pos_record(2_000_000, 2.5, 4))
}

#[test]
fn reads_header_info_params_data_and_messages() {
    let log = ULog::parse(&simple_log().0).unwrap();
    assert_eq!((log.version, log.start_timestamp), (1, 1234));
    assert_eq!(log.info_str("sys_name"), Some("autopilot"));
    assert_eq!(log.info.get("ver_hw_subtype"), Some(&Value::UInt(7)));
    assert_eq!(log.parameters.get("MC_ROLL_P"), Some(&Value::Float(6.5)));
    assert_eq!(log.parameters.get("SYS_AUTOSTART"), Some(&Value::Int(4001)));
    assert_eq!(
        log.parameter_changes,
        vec![ParameterChange { timestamp: 1_500_000, name: "MC_ROLL_P".into(), value: Value::Float(7.0) }]
    );
    assert_eq!(log.parameter_at("MC_ROLL_P", 1_000_000), Some(&Value::Float(6.5)));
    assert_eq!(log.parameter_at("MC_ROLL_P", 1_600_000), Some(&Value::Float(7.0)));
    assert_eq!(
        log.messages,
        vec![LoggedMessage { timestamp: 1_500_000, level: 6, tag: None, text: "Takeoff detected".into() }]
    );
    assert_eq!(log.series("pos", "x"), vec![(1_000_000, 1.5), (2_000_000, 2.5)]);
    assert_eq!(log.series("pos", "k"), vec![(1_000_000, -2.0), (2_000_000, 4.0)]);
    let pos = log.topic("pos", 0).unwrap();
    assert_eq!(pos.field_names().collect::<Vec<_>>(), ["timestamp", "x", "k"]);
    assert_eq!(pos.layout.size, 16);
    assert!(log.series("pos", "_padding0").is_empty(), "padding is no field");
    assert!(log.series("nope", "x").is_empty());
    assert_eq!(log.truncated, None);
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
}

#[test]
fn nested_formats_and_arrays_flatten_like_px4() {
    let mut rec = 5u64.to_le_bytes().to_vec();
    for v in [1.0f32, 0.0, 0.0, 0.5] {
        rec.extend_from_slice(&v.to_le_bytes());
    }
    for (rpm, temp) in [(1000i32, 30u8), (2000, 40)] {
        rec.extend_from_slice(&rpm.to_le_bytes());
        rec.push(temp);
        rec.push(0); // the nested format's padding
    }
    rec.extend_from_slice(&9.0f64.to_le_bytes());
    let bytes = Bytes::new(0)
        .format("esc:int32_t rpm;uint8_t temp;uint8_t _padding0;")
        // The outer format comes first: formats are resolved at subscription time.
        .format("report:uint64_t timestamp;float[4] q;esc[2] esc;double d;")
        .add(1, 0, "report")
        .data(0, &rec);
    let log = ULog::parse(&bytes.0).unwrap();
    let report = log.topic("report", 1).unwrap();
    assert!(log.topic("report", 0).is_none());
    let names: Vec<_> = report.field_names().collect();
    assert_eq!(
        names,
        ["timestamp", "q[0]", "q[1]", "q[2]", "q[3]", "esc[0].rpm", "esc[0].temp", "esc[1].rpm", "esc[1].temp", "d"]
    );
    assert_eq!(report.layout.size, 8 + 16 + 12 + 8);
    assert_eq!(report.value(0, "q[3]"), Some(0.5));
    assert_eq!(report.value(0, "esc[1].rpm"), Some(2000.0));
    assert_eq!(report.value(0, "esc[1].temp"), Some(40.0));
    assert_eq!(report.value(0, "d"), Some(9.0));
    assert_eq!(report.timestamps(), [5]);
}

#[test]
fn trailing_padding_may_be_left_out_of_a_record() {
    let rec = pos_record(7, 3.0, 1);
    let bytes = Bytes::new(0)
        .format("pos:uint64_t timestamp;float x;int16_t k;uint8_t[2] _padding0;")
        .add(0, 0, "pos")
        .data(0, &rec[..rec.len() - 2])
        // Shorter than the data fields: skipped with a warning.
        .data(0, &rec[..9]);
    let log = ULog::parse(&bytes.0).unwrap();
    assert_eq!(log.series("pos", "k"), vec![(7, 1.0)]);
    assert_eq!(log.warnings.len(), 1, "{:?}", log.warnings);
}

#[test]
fn multi_info_default_params_tagged_strings_sync_dropout_and_remove() {
    let mut multi = vec![0u8];
    multi.extend(Bytes::key_value(&[], "char[3] perf", b"abc"));
    let mut multi2 = vec![1u8];
    multi2.extend(Bytes::key_value(&[], "char[3] perf", b"def"));
    let default = Bytes::key_value(&[3], "float MPC_XY_P", &0.95f32.to_le_bytes());
    let mut tagged = vec![b'3'];
    tagged.extend_from_slice(&42u16.to_le_bytes());
    tagged.extend_from_slice(&77u64.to_le_bytes());
    tagged.extend_from_slice(b"motor failure");
    let bytes = Bytes::new(0)
        .format("t:uint64_t timestamp;uint8_t v;")
        .msg(b'M', &multi)
        .msg(b'M', &multi2)
        .msg(b'Q', &default)
        .add(0, 9, "t")
        .data(9, &[50, 0, 0, 0, 0, 0, 0, 0, 1])
        .msg(b'S', &[0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])
        .msg(b'O', &120u16.to_le_bytes())
        .msg(b'C', &tagged)
        .msg(b'X', b"an unknown message type is skipped")
        .msg(b'R', &9u16.to_le_bytes())
        .data(9, &[60, 0, 0, 0, 0, 0, 0, 0, 2]);
    let log = ULog::parse(&bytes.0).unwrap();
    assert_eq!(log.multi_info["perf"], vec![Value::Str("abc".into()), Value::Str("def".into())]);
    assert_eq!(
        log.default_parameters,
        vec![DefaultParameter { default_types: 3, name: "MPC_XY_P".into(), value: Value::Float(f64::from(0.95f32)) }]
    );
    assert_eq!(log.syncs, 1);
    assert_eq!(log.dropouts, vec![Dropout { timestamp: 50, duration_ms: 120 }]);
    assert_eq!(
        log.messages,
        vec![LoggedMessage { timestamp: 77, level: 3, tag: Some(42), text: "motor failure".into() }]
    );
    // The record after the removal is not the topic's.
    assert_eq!(log.series("t", "v"), vec![(50, 1.0)]);
    assert_eq!(log.warnings.len(), 1, "data after 'R': {:?}", log.warnings);
}

#[test]
fn a_truncated_file_reads_up_to_the_last_whole_message() {
    let full = simple_log().0;
    let whole = ULog::parse(&full).unwrap();
    // Cut inside the last data message: everything before it is there.
    let cut = full.len() - 5;
    let log = ULog::parse(&full[..cut]).unwrap();
    assert_eq!(log.series("pos", "x"), vec![(1_000_000, 1.5)]);
    assert_eq!(log.messages, whole.messages);
    assert_eq!(log.truncated, Some(full.len() - (3 + 2 + 16)));
    // Cut inside a message header.
    let log = ULog::parse(&full[..full.len() - (2 + 16 + 2)]).unwrap();
    assert!(log.truncated.is_some());
    // Only the header.
    let log = ULog::parse(&full[..HEADER_LEN]).unwrap();
    assert!(log.topics.is_empty() && log.truncated.is_none());
}

#[test]
fn appended_data_is_read_after_the_main_section() {
    // The main section ends with a partial message (a crash), then comes the appended data.
    let main_body = simple_log().0[HEADER_LEN + MSG_HEADER_LEN + FLAG_BITS_LEN..].to_vec();
    let partial = [24u8, 0, b'D', 3, 0, 0, 0];
    let offset = HEADER_LEN + MSG_HEADER_LEN + FLAG_BITS_LEN + main_body.len() + partial.len();
    let mut bytes = Bytes::new(1234).flags(INCOMPAT_DATA_APPENDED, [offset as u64, 0, 0]);
    bytes.0.extend_from_slice(&main_body);
    bytes.0.extend_from_slice(&partial);
    assert_eq!(bytes.0.len(), offset);
    let log = ULog::parse(&bytes.data(3, &pos_record(3_000_000, 3.5, 0)).0).unwrap();
    assert_eq!(log.incompat_flags[0], INCOMPAT_DATA_APPENDED);
    let xs: Vec<f64> = log.series("pos", "x").into_iter().map(|p| p.1).collect();
    assert_eq!(xs, [1.5, 2.5, 3.5]);
    assert_eq!(log.truncated, None);
    assert_eq!(log.warnings.len(), 1, "{:?}", log.warnings);
}

#[test]
fn bad_files_are_refused_with_a_clear_error() {
    let err = ULog::parse(b"").unwrap_err();
    assert!(matches!(err.kind, ErrorKind::Empty), "{err}");
    let err = ULog::parse(b"PK\x03\x04 not a log at all").unwrap_err();
    assert!(err.to_string().contains("not a ULog file"), "{err}");
    let err = ULog::parse(&MAGIC[..5]).unwrap_err();
    assert!(matches!(err.kind, ErrorKind::ShortHeader(5)), "{err}");
    let err = ULog::parse(&Bytes::new(0).flags(0x02, [0; 3]).0).unwrap_err();
    assert!(err.to_string().contains("incompatible"), "{err}");
    let mut other = Bytes::new(0).flags(0, [0; 3]).0;
    other[HEADER_LEN + 3 + 8 + 5] = 1;
    assert!(matches!(ULog::parse(&other).unwrap_err().kind, ErrorKind::IncompatibleFlags(_)));
    let path = std::env::temp_dir().join(format!("ulog-reader-missing-{}.ulg", std::process::id()));
    let err = ULog::read(&path).unwrap_err();
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
}

#[test]
fn malformed_definitions_are_skipped_not_fatal() {
    let bytes = Bytes::new(0)
        .format("no colon here")
        .format("loop:uint64_t timestamp;loop inner;")
        .add(0, 0, "loop")
        .add(0, 1, "missing")
        .info("bogus", b"")
        .format("ok:uint64_t timestamp;")
        .add(0, 2, "ok")
        .data(2, &5u64.to_le_bytes());
    let log = ULog::parse(&bytes.0).unwrap();
    assert_eq!(log.warnings.len(), 4, "{:?}", log.warnings);
    assert_eq!(log.series("ok", "timestamp"), vec![(5, 5.0)]);
}
