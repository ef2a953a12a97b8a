//! Fuzzes the Net F/T RDT datagram parser, request decoder, READCALINFO and XML parsers,
//! status decoding and sequence tracking: no input may panic, and what parses must
//! re-encode to the same bytes.
#![no_main]

use fmc_ati::netft::codec::{
    RdtRequest, SequenceTracker, StatusLayout, encode_calinfo, parse_calinfo, parse_datagram, parse_netft_xml,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(records) = parse_datagram(data) {
        let mut t = SequenceTracker::new();
        let mut out = Vec::with_capacity(data.len());
        for r in records {
            out.extend_from_slice(&r.encode());
            let _ = t.observe(r.rdt_sequence);
            let _ = StatusLayout::NetFt.decode(r.status);
            let _ = StatusLayout::Axia.decode(r.status);
        }
        assert_eq!(out, data);
    }
    if let Ok(r) = RdtRequest::decode(data) {
        assert_eq!(&r.encode()[..], data);
    }
    if let Ok(c) = parse_calinfo(data) {
        assert_eq!(&encode_calinfo(&c)[..], data);
    }
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = parse_netft_xml(text);
    }
});
