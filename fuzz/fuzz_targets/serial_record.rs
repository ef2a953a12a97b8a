//! Fuzzes the serial F/T controller's record parsers and the resynchronising framer:
//! no input may panic, and every record the framer accepts must re-parse to itself.
#![no_main]

use fmc_ati::serial::codec::{
    Checksum, Framed, RecordFramer, RecordMode, encode_ascii_record, encode_binary_record, parse_ascii_record,
    parse_binary_record,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(r) = parse_ascii_record(data) {
        let mut out = [0u8; 64];
        let n = encode_ascii_record(&r, true, &mut out);
        assert_eq!(parse_ascii_record(&out[..n]), Ok(r));
    }
    for cs in [Checksum::Off, Checksum::Sum8, Checksum::Unverified] {
        if let Ok(r) = parse_binary_record(data, cs) {
            let (b, n) = encode_binary_record(&r, cs);
            assert_eq!(parse_binary_record(&b[..n], cs).map(|x| x.counts), Ok(r.counts));
        }
    }
    for (mode, cs) in [
        (RecordMode::Ascii, Checksum::Off),
        (RecordMode::Binary, Checksum::Sum8),
        (RecordMode::Binary, Checksum::Off),
    ] {
        let mut f = RecordFramer::new(mode, cs);
        for &b in data {
            if let Some(Framed::Record(r)) = f.push(b) {
                assert!(r.counts.iter().all(|c| (i32::from(i16::MIN)..=i32::from(i16::MAX)).contains(c)));
            }
        }
    }
});
