//! The Net F/T side channels for calibration data (reference 2.5): HTTP
//! `GET /netftapi2.xml` (\[H\]) and TCP 49151 READCALINFO (\[M\]), plus the RDT-rate setter
//! `GET /comm.cgi?comrdtrate=N` (\[M\]). Blocking, with timeouts; off the hot path.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use super::codec::{
    CALINFO_REPLY_LEN, CalInfo, NetFtXml, calinfo_request, parse_calinfo, parse_netft_xml,
};
use crate::error::AtiError;

/// Largest HTTP reply accepted (netftapi2.xml is a few kB).
const MAX_REPLY: usize = 256 * 1024;

fn side(what: &'static str, detail: impl ToString) -> AtiError {
    AtiError::SideChannel {
        what,
        detail: detail.to_string(),
    }
}

/// Sends `GET path` (HTTP/1.0, no redirects followed) and returns the status code and body.
///
/// # Errors
/// [`AtiError::SideChannel`] on connection failure, timeout, an oversize or malformed reply.
pub fn http_get(
    addr: SocketAddr,
    path: &str,
    timeout: Duration,
) -> Result<(u16, String), AtiError> {
    let mut s = TcpStream::connect_timeout(&addr, timeout).map_err(|e| side("HTTP connect", e))?;
    s.set_read_timeout(Some(timeout))
        .map_err(|e| side("HTTP", e))?;
    s.set_write_timeout(Some(timeout))
        .map_err(|e| side("HTTP", e))?;
    let req = format!(
        "GET {path} HTTP/1.0\r\nHost: {}\r\nConnection: close\r\n\r\n",
        addr.ip()
    );
    s.write_all(req.as_bytes())
        .map_err(|e| side("HTTP request", e))?;
    let mut reply = Vec::new();
    s.take(MAX_REPLY as u64 + 1)
        .read_to_end(&mut reply)
        .map_err(|e| side("HTTP reply", e))?;
    if reply.len() > MAX_REPLY {
        return Err(side("HTTP reply", "larger than 256 kB"));
    }
    let text = String::from_utf8_lossy(&reply);
    let (head, body) = text
        .split_once("\r\n\r\n")
        .ok_or_else(|| side("HTTP reply", "no header terminator"))?;
    let status = head
        .lines()
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|c| c.parse::<u16>().ok())
        .ok_or_else(|| side("HTTP reply", "no status line"))?;
    Ok((status, body.to_string()))
}

/// Reads the active calibration from `http://addr/netftapi2.xml`.
///
/// # Errors
/// [`AtiError::SideChannel`] for transport or HTTP status failures; [`AtiError::Rdt`] for
/// a document without valid `cfgcpf`/`cfgcpt`/units.
pub fn fetch_netft_xml(addr: SocketAddr, timeout: Duration) -> Result<NetFtXml, AtiError> {
    let (status, body) = http_get(addr, "/netftapi2.xml", timeout)?;
    if status != 200 {
        return Err(side("GET /netftapi2.xml", format!("HTTP status {status}")));
    }
    Ok(parse_netft_xml(&body)?)
}

/// Sets the RDT output rate with `GET /comm.cgi?comrdtrate=N` (1..=7000 Hz on a Net F/T;
/// the box answers 302 Found on success).
///
/// # Errors
/// [`AtiError::Config`] for a rate outside 1..=7000; [`AtiError::SideChannel`] otherwise.
pub fn set_rdt_rate(addr: SocketAddr, rate_hz: u32, timeout: Duration) -> Result<(), AtiError> {
    if !(1..=7000).contains(&rate_hz) {
        return Err(AtiError::Config(format!(
            "RDT rate {rate_hz} Hz outside 1..=7000"
        )));
    }
    let (status, _) = http_get(addr, &format!("/comm.cgi?comrdtrate={rate_hz}"), timeout)?;
    if status == 302 || status == 200 {
        Ok(())
    } else {
        Err(side("GET /comm.cgi", format!("HTTP status {status}")))
    }
}

/// Reads the calibration with READCALINFO on the TCP command port (49151 on a Net F/T).
///
/// # Errors
/// [`AtiError::SideChannel`] for transport failures; [`AtiError::Rdt`] for a bad reply.
pub fn fetch_calinfo(addr: SocketAddr, timeout: Duration) -> Result<CalInfo, AtiError> {
    let mut s =
        TcpStream::connect_timeout(&addr, timeout).map_err(|e| side("READCALINFO connect", e))?;
    s.set_read_timeout(Some(timeout))
        .map_err(|e| side("READCALINFO", e))?;
    s.set_write_timeout(Some(timeout))
        .map_err(|e| side("READCALINFO", e))?;
    s.write_all(&calinfo_request())
        .map_err(|e| side("READCALINFO request", e))?;
    let mut b = [0u8; CALINFO_REPLY_LEN];
    s.read_exact(&mut b)
        .map_err(|e| side("READCALINFO reply", e))?;
    Ok(parse_calinfo(&b)?)
}
