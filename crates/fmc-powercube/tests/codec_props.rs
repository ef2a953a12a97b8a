//! Property tests of the M5 codec and the socketcand parser: encoding and decoding are
//! exact inverses, and no frame or text makes them panic.
#![allow(clippy::unwrap_used)]

use fmc_devices::{CanFrame, CanId};
use fmc_powercube::bus::socketcand::proto::{
    Message, WireFrame, WireTimestamp, format_frame, format_send, parse,
};
use fmc_powercube::codec::{
    BaudCode, BroadcastCommand, Command, DataType, HostMessage, ModuleId, ModuleMessage, Motion,
    MotionValue, ParamId, ParamValue, RawCurrent, Request, WireF32,
};
use proptest::prelude::*;

/// A finite float from any bits (the top exponent bit cleared when the bits are NaN or
/// infinite): every float a host frame carries is finite.
fn finite(bits: u32) -> f32 {
    let x = f32::from_bits(bits);
    if x.is_finite() {
        x
    } else {
        f32::from_bits(bits & !0x4000_0000)
    }
}

fn wire(bits: u32) -> WireF32 {
    WireF32::new("test", finite(bits)).unwrap()
}

fn value_of(ty: DataType, bits: u32) -> ParamValue {
    match ty {
        DataType::U8 => ParamValue::U8(bits as u8),
        DataType::U16 => ParamValue::U16(bits as u16),
        DataType::I16 => ParamValue::I16(bits as i16),
        DataType::I32 => ParamValue::I32(bits as i32),
        DataType::U32 => ParamValue::U32(bits),
        DataType::F32 => ParamValue::F32(finite(bits)),
        DataType::PosStateDio => ParamValue::U32(bits),
    }
}

fn request() -> impl Strategy<Value = Request> {
    let cmd = prop_oneof![
        Just(Command::Reset),
        Just(Command::Home),
        Just(Command::Halt),
        Just(Command::RecalcPid),
        Just(Command::SaveParameters)
    ];
    let param = (0..ParamId::ALL.len()).prop_map(|i| ParamId::ALL[i]);
    let motion = (0u8..9, any::<u32>(), any::<u16>(), any::<bool>()).prop_map(|(k, v, t, ext)| {
        let value = match k {
            0 => MotionValue::FRamp(wire(v)),
            1 => MotionValue::FStep {
                position: wire(v),
                time_ms: t,
            },
            2 => MotionValue::FVel(wire(v)),
            3 => MotionValue::FCur(wire(v)),
            4 => MotionValue::IRamp(v as i32),
            5 => MotionValue::IStep {
                position: v as i32,
                time_ms: t,
            },
            6 => MotionValue::IVel(v as i32),
            7 => MotionValue::ICur(RawCurrent::I16(v as i16)),
            _ => MotionValue::ICur(RawCurrent::I32(v as i32)),
        };
        Request::Motion(Motion {
            value,
            extended_ack: ext,
        })
    });
    prop_oneof![
        cmd.prop_map(Request::Simple),
        param.clone().prop_map(Request::Get),
        (param, any::<u32>())
            .prop_filter("settable", |(p, _)| p.data_type() != DataType::PosStateDio)
            .prop_map(|(p, bits)| Request::Set {
                param: p,
                value: value_of(p.data_type(), bits)
            }),
        motion,
    ]
}

proptest! {
    #[test]
    fn host_messages_round_trip_bit_exactly(id in 1u8..=31, req in request()) {
        let m = HostMessage::To(ModuleId::new(id).unwrap(), req);
        let f = m.encode().unwrap();
        let back = HostMessage::decode(&f).unwrap();
        prop_assert_eq!(back.encode().unwrap(), f);
        // NaN-safe comparison through the debug form (bit patterns are kept).
        prop_assert_eq!(format!("{back:?}"), format!("{m:?}"));
    }

    #[test]
    fn no_float_a_host_frame_carries_is_ever_non_finite(id in 1u8..=31, sub in prop::sample::select(vec![4u8, 7, 8, 14, 17, 18]), bits in any::<u32>(), v in any::<f64>()) {
        // Built from f64 (checked after the conversion to f32) ...
        let built = MotionValue::velocity(v);
        prop_assert_eq!(built.is_ok(), (v as f32).is_finite());
        // ... or decoded from any bytes: a decoded motion float is finite.
        let b = bits.to_le_bytes();
        let f = CanFrame::new(CanId::new(0x0e0 + u16::from(id)).unwrap(), &[0x0b, sub, b[0], b[1], b[2], b[3]]).unwrap();
        match HostMessage::decode(&f) {
            Ok(HostMessage::To(_, Request::Motion(m))) => match m.value {
                MotionValue::FRamp(w) | MotionValue::FVel(w) | MotionValue::FCur(w) => {
                    prop_assert!(w.get().is_finite());
                    prop_assert!(f32::from_bits(bits).is_finite());
                }
                other => prop_assert!(false, "{other:?}"),
            },
            Ok(other) => prop_assert!(false, "{other:?}"),
            Err(_) => prop_assert!(!f32::from_bits(bits).is_finite()),
        }
    }

    #[test]
    fn broadcasts_round_trip(k in 0u8..7, padded in any::<bool>(), code in 0u8..4) {
        let command = match k {
            0 => BroadcastCommand::Reset,
            1 => BroadcastCommand::Home,
            2 => BroadcastCommand::Halt,
            3 => BroadcastCommand::Watchdog,
            4 => BroadcastCommand::SavePosition,
            5 => BroadcastCommand::StartMotion,
            _ => BroadcastCommand::SetBaudRate(BaudCode::from_code(code).unwrap()),
        };
        let padded = padded && !matches!(command, BroadcastCommand::SetBaudRate(_));
        let m = HostMessage::Broadcast { command, padded };
        prop_assert_eq!(HostMessage::decode(&m.encode().unwrap()).unwrap(), m);
    }

    #[test]
    fn any_frame_decodes_or_errors_and_decoded_frames_re_encode(raw in 0u16..0x800, data in proptest::collection::vec(any::<u8>(), 0..=8)) {
        let f = CanFrame::new(CanId::new(raw).unwrap(), &data).unwrap();
        if let Ok(m) = HostMessage::decode(&f) {
            prop_assert_eq!(m.encode().unwrap(), f);
        }
        if let Ok(m) = ModuleMessage::decode(&f) {
            prop_assert_eq!(m.encode().unwrap(), f);
        }
    }

    #[test]
    fn socketcand_frames_and_sends_round_trip(id in 0u32..0x2000_0000, ext in any::<bool>(), data in proptest::collection::vec(any::<u8>(), 0..=8), secs in any::<u32>(), micros in 0u32..1_000_000) {
        let id = if ext { id } else { id & 0x7ff };
        let f = WireFrame::new(id, ext, &data).unwrap();
        let mut buf = [0u8; 64];
        let ts = WireTimestamp { secs: u64::from(secs), micros };
        let n = format_frame(&f, ts, &mut buf);
        prop_assert_eq!(parse(&buf[..n]), Ok(Message::Frame { frame: f, timestamp: ts }));
        let n = format_send(&f, &mut buf);
        prop_assert_eq!(parse(&buf[..n]), Ok(Message::Send(f)));
    }

    #[test]
    fn socketcand_parser_never_panics(text in "\\PC{0,80}") {
        let _ = parse(text.as_bytes());
        let _ = parse(format!("<{text}>").as_bytes());
    }
}
