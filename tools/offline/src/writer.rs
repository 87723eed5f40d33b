//! The output files of an offline run: the poses CSV ([`PoseWriter`]) and
//! the fused-pose messages at full precision ([`FusedWriter`]).

use crate::fixed::{push_fixed, push_u64};
use crate::{Row, status_name};
use shared_types::FusedPose;
use std::io::{self, Write};

/// Writes the poses CSV: `t,x,y,theta,status,local_support,global_support,reset`.
pub struct PoseWriter<W: Write> {
    out: W,
    last_resets: u32,
    line: Vec<u8>,
}

impl<W: Write> PoseWriter<W> {
    /// Starts the file with its header line.
    pub fn new(mut out: W) -> io::Result<Self> {
        out.write_all(b"t,x,y,theta,status,local_support,global_support,reset\n")?;
        Ok(Self {
            out,
            last_resets: 0,
            line: Vec::with_capacity(128),
        })
    }

    /// Writes one row; `reset` is 1 on the row where the reset count grew.
    pub fn write(&mut self, row: &Row) -> io::Result<()> {
        let o = &row.out;
        let reset = (o.resets > self.last_resets) as u8;
        self.last_resets = o.resets;
        // the bytes of "{:.4},{:.6},{:.6},{:.6},{},{},{},{}\n" (fixed.rs)
        let l = &mut self.line;
        l.clear();
        push_fixed(l, row.t, 4);
        for v in [o.pose.x, o.pose.y, o.pose.theta] {
            l.push(b',');
            push_fixed(l, v, 6);
        }
        l.push(b',');
        l.extend_from_slice(status_name(o.status).as_bytes());
        for n in [o.local_support, o.global_support, u32::from(reset)] {
            l.push(b',');
            push_u64(l, u64::from(n));
        }
        l.push(b'\n');
        self.out.write_all(l)
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Writes fused-pose messages at full precision, one line per odometry
/// sample: `stamp_ns,x,y,theta,status,resets,cov0,...,cov8` (each number
/// the shortest text that reads back to the same `f64`): the file
/// `claploc localize --fused` and `claploc trace replay --lockstep --fused`
/// write, equal byte for byte when the two runs are.
pub struct FusedWriter<W: Write> {
    out: W,
}

impl<W: Write> FusedWriter<W> {
    /// Starts the file with its header line.
    pub fn new(mut out: W) -> io::Result<Self> {
        out.write_all(b"stamp_ns,x,y,theta,status,resets")?;
        for i in 0..9 {
            write!(out, ",cov{i}")?;
        }
        out.write_all(b"\n")?;
        Ok(Self { out })
    }

    /// Writes one message.
    pub fn write(&mut self, m: &FusedPose) -> io::Result<()> {
        write!(
            self.out,
            "{},{},{},{},{},{}",
            m.header.stamp_ns, m.pose.x, m.pose.y, m.pose.theta, m.status, m.resets
        )?;
        for c in m.cov {
            write!(self.out, ",{c}")?;
        }
        self.out.write_all(b"\n")
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}
