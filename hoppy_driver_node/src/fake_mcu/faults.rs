//! Faults the fake microcontroller can inject, and their one-line text form
//! (`drop 5`, `fault 0x04 100`...), used by the `hoppy fake-mcu` control channel on stdin.

use crate::DriverError;
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// One fault to inject.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Fault {
    /// `drop N`: do not send the next N sensor frames (their sequence numbers are used up).
    Drop(u32),
    /// `corrupt N`: flip one bit in each of the next N sensor frames (never creating 0x00).
    Corrupt(u32),
    /// `truncate N`: cut each of the next N sensor frames to half its length.
    Truncate(u32),
    /// `garbage N`: send N random bytes, then a delimiter.
    Garbage(u32),
    /// `corrupt-rx N`: corrupt the next N frames received from the host.
    CorruptRx(u32),
    /// `delay MS`: hold everything sent for MS milliseconds, then send it as one burst.
    Delay(u64),
    /// `stall MS`: send nothing for MS milliseconds (control loop and watchdog keep running).
    Stall(u64),
    /// `disconnect MS`: close the pseudo-terminal, open a new one after MS milliseconds and
    /// move the link to it (the firmware keeps running, as when a USB cable is pulled).
    Disconnect(u64),
    /// `fault BITS MS`: raise fault bits (outputs zero) for MS milliseconds.
    FaultFlag {
        /// Fault bits (`protocol::status::FAULT_*`).
        bits: u8,
        /// Duration, ms.
        ms: u64,
    },
    /// `reset`: reboot the firmware (clock, sequence numbers and encoder counts restart).
    Reset,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::Drop(n) => write!(f, "drop {n}"),
            Fault::Corrupt(n) => write!(f, "corrupt {n}"),
            Fault::Truncate(n) => write!(f, "truncate {n}"),
            Fault::Garbage(n) => write!(f, "garbage {n}"),
            Fault::CorruptRx(n) => write!(f, "corrupt-rx {n}"),
            Fault::Delay(ms) => write!(f, "delay {ms}"),
            Fault::Stall(ms) => write!(f, "stall {ms}"),
            Fault::Disconnect(ms) => write!(f, "disconnect {ms}"),
            Fault::FaultFlag { bits, ms } => write!(f, "fault {bits:#04x} {ms}"),
            Fault::Reset => write!(f, "reset"),
        }
    }
}

fn bad(line: &str, why: &str) -> DriverError {
    DriverError::InvalidParam {
        name: "fault".into(),
        reason: format!("`{line}`: {why}"),
    }
}

fn parse_u64(text: Option<&str>, line: &str) -> Result<u64, DriverError> {
    let t = text.ok_or_else(|| bad(line, "missing number"))?;
    let r = match t.strip_prefix("0x") {
        Some(hex) => u64::from_str_radix(hex, 16),
        None => t.parse(),
    };
    r.map_err(|_| bad(line, "not a number"))
}

impl FromStr for Fault {
    type Err = DriverError;

    /// # Examples
    /// ```
    /// # use hoppy_driver_node::fake_mcu::Fault;
    /// assert_eq!("drop 5".parse::<Fault>().unwrap(), Fault::Drop(5));
    /// assert_eq!("fault 0x04 100".parse::<Fault>().unwrap(), Fault::FaultFlag { bits: 4, ms: 100 });
    /// assert!("explode".parse::<Fault>().is_err());
    /// ```
    fn from_str(line: &str) -> Result<Self, DriverError> {
        let mut it = line.split_whitespace();
        let word = it.next().ok_or_else(|| bad(line, "empty"))?;
        let n32 = |it: &mut std::str::SplitWhitespace<'_>| -> Result<u32, DriverError> {
            u32::try_from(parse_u64(it.next(), line)?).map_err(|_| bad(line, "too large"))
        };
        let fault = match word {
            "drop" => Fault::Drop(n32(&mut it)?),
            "corrupt" => Fault::Corrupt(n32(&mut it)?),
            "truncate" => Fault::Truncate(n32(&mut it)?),
            "garbage" => Fault::Garbage(n32(&mut it)?),
            "corrupt-rx" => Fault::CorruptRx(n32(&mut it)?),
            "delay" => Fault::Delay(parse_u64(it.next(), line)?),
            "stall" => Fault::Stall(parse_u64(it.next(), line)?),
            "disconnect" => Fault::Disconnect(parse_u64(it.next(), line)?),
            "fault" => {
                let bits = u8::try_from(parse_u64(it.next(), line)?)
                    .map_err(|_| bad(line, "bits must fit in a byte"))?;
                Fault::FaultFlag {
                    bits,
                    ms: parse_u64(it.next(), line)?,
                }
            }
            "reset" => Fault::Reset,
            _ => return Err(bad(line, "unknown fault")),
        };
        if it.next().is_some() {
            return Err(bad(line, "trailing words"));
        }
        Ok(fault)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_roundtrip() {
        let all = [
            Fault::Drop(3),
            Fault::Corrupt(1),
            Fault::Truncate(2),
            Fault::Garbage(100),
            Fault::CorruptRx(4),
            Fault::Delay(30),
            Fault::Stall(200),
            Fault::Disconnect(500),
            Fault::FaultFlag { bits: 0x21, ms: 10 },
            Fault::Reset,
        ];
        for f in all {
            assert_eq!(f.to_string().parse::<Fault>().unwrap(), f);
        }
        assert!("drop".parse::<Fault>().is_err());
        assert!("drop 1 2".parse::<Fault>().is_err());
        assert!("fault 0x100 1".parse::<Fault>().is_err());
    }
}
