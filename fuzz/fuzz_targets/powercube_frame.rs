//! Fuzzes the PowerCube M5 frame decoders (host → module and module → host): no input
//! may panic, and every frame that decodes must re-encode to the same identifier and
//! bytes (encoding and decoding are exact inverses). Also feeds every decodable host
//! frame to a simulated module, which must not panic either.
#![no_main]

use fmc_devices::{CanFrame, CanId, Timestamp};
use fmc_powercube::codec::{HostMessage, ModuleId, ModuleMessage};
use fmc_powercube::sim::{ModuleSpec, SimModule};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let raw = u16::from_le_bytes([data[0], data[1]]) & 0x7ff;
    let payload = &data[2..data.len().min(10)];
    let (Ok(id), true) = (CanId::new(raw), payload.len() <= 8) else {
        return;
    };
    let Ok(frame) = CanFrame::new(id, payload) else {
        return;
    };
    if let Ok(m) = HostMessage::decode(&frame) {
        let back = m.encode().expect("a decoded host message encodes");
        assert_eq!(back, frame, "host message {m:?}");
        if let (Ok(mid), Ok(spec)) = (ModuleId::new(1), ModuleSpec::pr090()) {
            if let Ok(mut sim) = SimModule::new(mid, spec) {
                let _ = sim.handle(Timestamp::from_millis(1), &frame);
                let _ = sim.handle(Timestamp::from_millis(50), &frame);
            }
        }
    }
    if let Ok(m) = ModuleMessage::decode(&frame) {
        let back = m.encode().expect("a decoded module message encodes");
        assert_eq!(back, frame, "module message {m:?}");
    }
});
