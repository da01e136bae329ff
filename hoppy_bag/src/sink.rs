//! Crash-safe MCAP file storage.
//!
//! The MCAP writer writes into an in-memory [`Tail`]; whole records are then committed to the
//! file so that the file is a valid MCAP at every moment, even if the process is killed:
//!
//! ```text
//! [magic][header][chunk][message indexes]...[DataEnd pad record ........][footer][magic]
//!                                           ^ committed                   ^ capacity - 37
//! ```
//!
//! Past the committed records sits a `DataEnd` record whose content is padded up to a footer
//! (summary offset 0) and the end magic at the end of the preallocated (sparse) file. Readers
//! that scan linearly read the committed records, skip the padded `DataEnd` and stop at the
//! footer. A commit writes the new records' bytes (all but their first 9, the record header)
//! plus a new pad header into the padding, where no reader looks, then writes the 9 header
//! bytes over the old pad header: a single 9-byte write, which a kill cannot split. When the
//! padding runs out the file grows; that takes two small writes, and a kill between them
//! leaves a file that only a linear reader which stops at the first footer (the Python `mcap`
//! package, this crate's reader) reads, until rewritten. Growth is geometric, so this is rare.
//! On finish the real `DataEnd`, summary and footer replace the pad and the file is cut to size.

use std::fs::{File, OpenOptions};
use std::io::{self, Seek, SeekFrom, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use crate::error::io_err;
use crate::Result;

/// MCAP magic bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Footer record (opcode, length, 20 bytes) plus the end magic.
const FOOTER_AND_MAGIC: u64 = 9 + 20 + 8;
/// The pad `DataEnd` record's header and CRC field.
const PAD_HEADER: u64 = 9 + 4;
const OP_DATA_END: u8 = 0x0F;
const OP_FOOTER: u8 = 0x02;
const PAGE: u64 = 4096;
const MIN_GROWTH: u64 = 1 << 20;
const MAX_GROWTH: u64 = 64 << 20;

#[derive(Debug, Default)]
struct TailBuf {
    /// File offset of `buf[0]`.
    base: u64,
    buf: Vec<u8>,
    /// Logical stream position.
    pos: u64,
}

/// The not yet committed end of the logical MCAP stream; cloned handles share one buffer.
#[derive(Debug, Clone, Default)]
pub(crate) struct Tail(Arc<Mutex<TailBuf>>);

impl Tail {
    fn lock(&self) -> MutexGuard<'_, TailBuf> {
        // A poisoned lock only means a panic elsewhere mid-write; the bytes are still there.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Takes the buffered bytes (which must end at the stream position) and advances the base.
    pub(crate) fn take(&self) -> io::Result<Vec<u8>> {
        let mut t = self.lock();
        if t.pos != t.base + t.buf.len() as u64 {
            return Err(io::Error::other(
                "MCAP writer is not at the end of its stream",
            ));
        }
        t.base = t.pos;
        // Copy out and keep the warm buffer: regrowing a fresh one costs page faults and
        // reallocations of up to a chunk per commit.
        let out = t.buf.clone();
        t.buf.clear();
        Ok(out)
    }
}

impl Write for Tail {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        let mut t = self.lock();
        let start = usize::try_from(t.pos - t.base).map_err(io::Error::other)?;
        let end = start + data.len();
        if end > t.buf.len() {
            t.buf.resize(end, 0);
        }
        t.buf[start..end].copy_from_slice(data);
        t.pos += data.len() as u64;
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for Tail {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        let mut t = self.lock();
        let end = t.base + t.buf.len() as u64;
        let target = match to {
            SeekFrom::Start(n) => Some(n),
            SeekFrom::End(d) => end.checked_add_signed(d),
            SeekFrom::Current(d) => t.pos.checked_add_signed(d),
        };
        match target {
            Some(n) if n >= t.base => {
                t.pos = n;
                Ok(n)
            }
            _ => Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "seek into already committed MCAP bytes",
            )),
        }
    }
}

/// An MCAP file that stays valid while records are appended.
#[derive(Debug)]
pub(crate) struct SafeFile {
    file: File,
    path: PathBuf,
    /// End of the committed records (where the pad record starts).
    committed: u64,
    /// File length; the footer sits at `capacity - 37`.
    capacity: u64,
}

fn round_up(n: u64) -> u64 {
    n.div_ceil(PAGE) * PAGE
}

fn footer_and_magic() -> [u8; FOOTER_AND_MAGIC as usize] {
    let mut out = [0u8; FOOTER_AND_MAGIC as usize];
    out[0] = OP_FOOTER;
    out[1..9].copy_from_slice(&20u64.to_le_bytes());
    // summary_start, summary_offset_start and summary_crc stay 0: no summary yet.
    out[29..].copy_from_slice(MAGIC);
    out
}

impl SafeFile {
    /// Creates a new file holding `prefix` (magic and header) as a valid, empty MCAP.
    pub(crate) fn create(path: &Path, prefix: &[u8], reserve: u64) -> Result<Self> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(io_err("create", path))?;
        let committed = prefix.len() as u64;
        let capacity = round_up(committed + PAD_HEADER + FOOTER_AND_MAGIC + reserve.max(PAGE));
        let me = Self {
            file,
            path: path.to_owned(),
            committed,
            capacity,
        };
        me.write_at(prefix, 0)?;
        me.write_at(&me.pad_header(committed), committed)?;
        me.write_at(&footer_and_magic(), capacity - FOOTER_AND_MAGIC)?;
        Ok(me)
    }

    /// Bytes of committed records, including the file's magic and header.
    pub(crate) fn committed_len(&self) -> u64 {
        self.committed
    }

    fn write_at(&self, data: &[u8], offset: u64) -> Result<()> {
        self.file
            .write_all_at(data, offset)
            .map_err(io_err("write", &self.path))
    }

    /// The pad record header for a pad starting at `at`.
    fn pad_header(&self, at: u64) -> [u8; PAD_HEADER as usize] {
        let mut out = [0u8; PAD_HEADER as usize];
        out[0] = OP_DATA_END;
        let len = self.capacity - FOOTER_AND_MAGIC - at - 9;
        out[1..9].copy_from_slice(&len.to_le_bytes());
        out
    }

    /// Makes room for `extra` more bytes of records plus the pad header.
    fn reserve(&mut self, extra: u64) -> Result<()> {
        let needed = self.committed + extra + PAD_HEADER + FOOTER_AND_MAGIC;
        if needed <= self.capacity {
            return Ok(());
        }
        let growth = (self.capacity / 2).clamp(MIN_GROWTH, MAX_GROWTH);
        let new_capacity = round_up(needed.max(self.capacity + growth));
        // 1. A new footer at the new end (the old one still ends a linear scan).
        self.write_at(&footer_and_magic(), new_capacity - FOOTER_AND_MAGIC)?;
        // 2. Stretch the pad over the old footer to the new one.
        self.capacity = new_capacity;
        let header = self.pad_header(self.committed);
        self.write_at(&header[1..9], self.committed + 1)?;
        Ok(())
    }

    /// Appends complete records (at least one 9-byte record header).
    pub(crate) fn commit(&mut self, records: &[u8]) -> Result<()> {
        if records.is_empty() {
            return Ok(());
        }
        if records.len() < 9 {
            return Err(crate::Error::Io {
                action: "commit",
                path: self.path.clone(),
                source: io::Error::other("fewer bytes than a record header"),
            });
        }
        let len = records.len() as u64;
        self.reserve(len)?;
        let new_end = self.committed + len;
        let mut body = Vec::with_capacity(records.len() + PAD_HEADER as usize);
        body.extend_from_slice(&records[9..]);
        body.extend_from_slice(&self.pad_header(new_end));
        self.write_at(&body, self.committed + 9)?;
        self.write_at(&records[..9], self.committed)?;
        self.committed = new_end;
        Ok(())
    }

    /// Writes the closing records (ending with the real footer and magic) and cuts the file.
    pub(crate) fn finish(&mut self, records: &[u8]) -> Result<()> {
        if records.len() < 9 {
            return Err(crate::Error::Io {
                action: "finish",
                path: self.path.clone(),
                source: io::Error::other("no closing records"),
            });
        }
        let len = records.len() as u64;
        self.reserve(len)?;
        self.write_at(&records[9..], self.committed + 9)?;
        let end = self.committed + len;
        self.file
            .set_len(end)
            .map_err(io_err("truncate", &self.path))?;
        self.write_at(&records[..9], self.committed)?;
        self.committed = end;
        self.capacity = end;
        self.file.sync_data().map_err(io_err("sync", &self.path))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("hoppy_bag_sink_{}_{name}", std::process::id()));
        let _ = std::fs::remove_file(&dir);
        dir
    }

    #[test]
    fn tail_refuses_to_seek_into_committed_bytes() {
        let mut t = Tail::default();
        t.write_all(b"abcdef").unwrap();
        t.seek(SeekFrom::Start(2)).unwrap();
        t.write_all(b"XY").unwrap();
        t.seek(SeekFrom::End(0)).unwrap();
        assert_eq!(t.take().unwrap(), b"abXYef");
        assert!(t.seek(SeekFrom::Start(3)).is_err());
        t.write_all(b"g").unwrap();
        assert_eq!(t.take().unwrap(), b"g");
    }

    #[test]
    fn file_layout_stays_a_valid_record_sequence_through_growth() {
        let path = tmp("layout");
        let mut prefix = MAGIC.to_vec();
        prefix.extend_from_slice(&[1, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]); // header-ish record
        let mut f = SafeFile::create(&path, &prefix, 0).unwrap();
        // Commit fake records (opcode 0x80, private) until the file has grown several times.
        let mut expected = prefix.clone();
        for i in 0..600u32 {
            let body = vec![(i % 251) as u8; 3000 + i as usize];
            let mut rec = vec![0x80];
            rec.extend_from_slice(&(body.len() as u64).to_le_bytes());
            rec.extend_from_slice(&body);
            f.commit(&rec).unwrap();
            expected.extend_from_slice(&rec);
            if i % 97 == 0 {
                check(&std::fs::read(&path).unwrap(), &expected);
            }
        }
        assert!(f.capacity > (1 << 21), "grew: {}", f.capacity);
        check(&std::fs::read(&path).unwrap(), &expected);
        let _ = std::fs::remove_file(&path);
    }

    /// Parses the file as records: the committed prefix, one padded DataEnd, footer, magic.
    fn check(bytes: &[u8], expected: &[u8]) {
        assert_eq!(&bytes[..expected.len()], expected);
        let mut at = expected.len();
        assert_eq!(bytes[at], OP_DATA_END);
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
        assert_eq!(bytes[at], OP_FOOTER);
        assert_eq!(at + FOOTER_AND_MAGIC as usize, bytes.len());
        assert_eq!(&bytes[bytes.len() - 8..], MAGIC);
    }
}
