//! Fuzzes the socketcand stream framer and message parser: no input may panic; every
//! `< frame >` and `< send >` that parses must format and parse back to the same value.
#![no_main]

use fmc_can::socketcand::proto::{Framer, Message, format_frame, format_send, parse};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut framer = Framer::new();
    // Feed in two pieces to exercise partial messages.
    let cut = data.first().map_or(0, |b| usize::from(*b)).min(data.len());
    let mut buf = [0u8; 64];
    for piece in [&data[..cut], &data[cut..]] {
        framer.extend(piece);
        while let Some(m) = framer.next_message() {
            match parse(m) {
                Ok(Message::Frame { frame, timestamp }) => {
                    let n = format_frame(&frame, timestamp, &mut buf);
                    assert_eq!(parse(&buf[..n]), Ok(Message::Frame { frame, timestamp }));
                }
                Ok(Message::Send(frame)) => {
                    let n = format_send(&frame, &mut buf);
                    assert_eq!(parse(&buf[..n]), Ok(Message::Send(frame)));
                }
                _ => {}
            }
        }
    }
    let _ = parse(data);
});
