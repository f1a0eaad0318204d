//! CDR (the ROS 2 wire format, XCDR1 plain) decoding of the few message types a touch
//! recording needs.
//!
//! A small cursor rather than the `cdr` crate: that crate allocates a buffer of the length a
//! string or sequence declares before checking it against the bytes, so one corrupt length field
//! asks for gigabytes; here every length is checked against what is left first, and strings are
//! borrowed (a joint-state message's names cost no allocation).

/// What went wrong decoding a message, with the byte offset in its payload.
#[derive(Debug)]
pub struct CdrError {
    /// Offset of the field in the message (after the 4-byte encapsulation header).
    pub offset: usize,
    /// What was expected there.
    pub what: String,
}

type Result<T> = std::result::Result<T, CdrError>;

/// A reading position in a CDR message.
pub struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Cursor<'a> {
    /// Reads the encapsulation header (`00 01`: little endian, `00 00`: big endian; the two
    /// option bytes are ignored) and positions at the payload.
    pub fn new(bytes: &'a [u8]) -> Result<Self> {
        if bytes.len() < 4 {
            return Err(CdrError { offset: 0, what: format!("{} bytes: shorter than a CDR header", bytes.len()) });
        }
        let little = match (bytes[0], bytes[1]) {
            (0, 1) => true,
            (0, 0) => false,
            (a, b) => {
                return Err(CdrError { offset: 0, what: format!("encapsulation {a:02x} {b:02x} is not plain CDR") });
            }
        };
        Ok(Cursor { data: &bytes[4..], pos: 0, little })
    }

    fn fail<T>(&self, what: impl Into<String>) -> Result<T> {
        Err(CdrError { offset: self.pos, what: what.into() })
    }

    fn take(&mut self, n: usize, align: usize, what: &str) -> Result<&'a [u8]> {
        let start = self.pos.next_multiple_of(align);
        match start.checked_add(n).filter(|&end| end <= self.data.len()) {
            Some(end) => {
                self.pos = end;
                Ok(&self.data[start..end])
            }
            None => self.fail(format!("{what}: the message ends after {} bytes", self.data.len())),
        }
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N]> {
        Ok(self.take(N, N, what)?.try_into().expect("took N bytes"))
    }

    /// An unsigned byte.
    pub fn u8(&mut self, what: &str) -> Result<u8> {
        Ok(self.take(1, 1, what)?[0])
    }

    /// A boolean (one byte, 0 or 1).
    pub fn bool(&mut self, what: &str) -> Result<bool> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            b => self.fail(format!("{what}: {b} is not a boolean")),
        }
    }

    /// A 32-bit unsigned integer.
    pub fn u32(&mut self, what: &str) -> Result<u32> {
        let b = self.array::<4>(what)?;
        Ok(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    /// A 32-bit signed integer.
    pub fn i32(&mut self, what: &str) -> Result<i32> {
        Ok(self.u32(what)? as i32)
    }

    /// A 32-bit float.
    pub fn f32(&mut self, what: &str) -> Result<f32> {
        Ok(f32::from_bits(self.u32(what)?))
    }

    /// A 64-bit float.
    pub fn f64(&mut self, what: &str) -> Result<f64> {
        let b = self.array::<8>(what)?;
        Ok(f64::from_bits(if self.little { u64::from_le_bytes(b) } else { u64::from_be_bytes(b) }))
    }

    /// A sequence length, checked against the bytes left at `min_size` bytes per element.
    pub fn len(&mut self, min_size: usize, what: &str) -> Result<usize> {
        let n = self.u32(what)? as usize;
        if n.saturating_mul(min_size) > self.data.len() - self.pos {
            return self.fail(format!("{what}: {n} elements declared, more than the message holds"));
        }
        Ok(n)
    }

    /// A string (length with the terminating NUL, the bytes, the NUL), borrowed.
    pub fn string(&mut self, what: &str) -> Result<&'a str> {
        let range = self.string_range(what)?;
        Ok(std::str::from_utf8(&self.data[range]).expect("checked by string_range"))
    }

    /// Where the next string's text lies in the payload (checked to be UTF-8).
    fn string_range(&mut self, what: &str) -> Result<std::ops::Range<usize>> {
        let n = self.len(1, what)?;
        if n == 0 {
            return self.fail(format!("{what}: a string of length 0 (CDR strings end in NUL)"));
        }
        let bytes = self.take(n, 1, what)?;
        let (text, nul) = bytes.split_at(n - 1);
        if nul != [0] {
            return self.fail(format!("{what}: the string does not end in NUL"));
        }
        if std::str::from_utf8(text).is_err() {
            return self.fail(format!("{what}: not UTF-8"));
        }
        Ok(self.pos - n..self.pos - 1)
    }

    /// A sequence of 64-bit floats.
    pub fn f64_seq(&mut self, what: &str, out: &mut Vec<f64>) -> Result<()> {
        let n = self.len(8, what)?;
        out.clear();
        for _ in 0..n {
            out.push(self.f64(what)?);
        }
        Ok(())
    }

    /// Checks that the message ends here (up to alignment padding): bytes left over mean the
    /// message is not of the declared type.
    pub fn finish(&self, type_name: &str) -> Result<()> {
        if self.data.len() - self.pos >= 8 {
            return self.fail(format!(
                "{} bytes left over after a complete {type_name}: the bytes are not of the declared type",
                self.data.len() - self.pos
            ));
        }
        Ok(())
    }
}

/// `builtin_interfaces/msg/Time` as ns since the epoch; `None` for the zero stamp (unset).
pub fn stamp(c: &mut Cursor) -> Result<Option<i64>> {
    let sec = c.i32("header.stamp.sec")?;
    let nanosec = c.u32("header.stamp.nanosec")?;
    if nanosec >= 1_000_000_000 {
        return c.fail(format!("header.stamp.nanosec: {nanosec} is not below 1e9"));
    }
    Ok(((sec, nanosec) != (0, 0)).then(|| i64::from(sec) * 1_000_000_000 + i64::from(nanosec)))
}

/// `std_msgs/msg/Header`: the stamp (the frame id is read and dropped).
pub fn header(c: &mut Cursor) -> Result<Option<i64>> {
    let t = stamp(c)?;
    c.string("header.frame_id")?;
    Ok(t)
}

/// `sensor_msgs/msg/JointState`, decoded into buffers reused from message to message.
#[derive(Default)]
pub struct JointState {
    /// `header.stamp` (None when zero).
    pub stamp: Option<i64>,
    /// Where each joint name lies in the payload ([`JointState::name`] reads it).
    names: Vec<std::ops::Range<usize>>,
    /// Positions (rad or m), one per name.
    pub position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

impl JointState {
    /// Decodes `bytes` into `self`, reusing its buffers.
    pub fn decode(&mut self, bytes: &[u8]) -> Result<()> {
        let mut c = Cursor::new(bytes)?;
        self.stamp = header(&mut c)?;
        let n = c.len(5, "name")?;
        self.names.clear();
        for _ in 0..n {
            let r = c.string_range("name")?;
            self.names.push(r);
        }
        c.f64_seq("position", &mut self.position)?;
        c.f64_seq("velocity", &mut self.velocity)?;
        c.f64_seq("effort", &mut self.effort)?;
        c.finish("sensor_msgs/msg/JointState")?;
        if self.position.len() != self.names.len() {
            return c.fail(format!("{} names but {} positions", self.names.len(), self.position.len()));
        }
        Ok(())
    }

    /// The number of joints in the message.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the message names no joint.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Name `i` of the message last decoded from `bytes`.
    pub fn name<'b>(&self, bytes: &'b [u8], i: usize) -> &'b str {
        std::str::from_utf8(&bytes[4..][self.names[i].clone()]).expect("checked when decoded")
    }
}

/// `std_msgs/msg/String`.
pub fn string_msg(bytes: &[u8]) -> Result<&str> {
    let mut c = Cursor::new(bytes)?;
    let s = c.string("data")?;
    c.finish("std_msgs/msg/String")?;
    Ok(s)
}

/// `std_msgs/msg/Bool`.
pub fn bool_msg(bytes: &[u8]) -> Result<bool> {
    let mut c = Cursor::new(bytes)?;
    let b = c.bool("data")?;
    c.finish("std_msgs/msg/Bool")?;
    Ok(b)
}

/// `std_msgs/msg/Empty` (one padding byte on the wire).
pub fn empty_msg(bytes: &[u8]) -> Result<()> {
    Cursor::new(bytes)?.finish("std_msgs/msg/Empty")
}

/// `ur_msgs/msg/IOStates`: the state of digital input `pin`, if the message lists it.
pub fn io_states_input(bytes: &[u8], pin: u8) -> Result<Option<bool>> {
    let mut c = Cursor::new(bytes)?;
    let mut found = None;
    // digital_in_states, digital_out_states, flag_states: Digital {uint8 pin, bool state}.
    for (k, what) in ["digital_in_states", "digital_out_states", "flag_states"].into_iter().enumerate() {
        let n = c.len(2, what)?;
        for _ in 0..n {
            let p = c.u8(what)?;
            let state = c.bool(what)?;
            if k == 0 && p == pin {
                found = Some(state);
            }
        }
    }
    // analog_in_states, analog_out_states: Analog {uint8 pin, float32 domain, float32 state}.
    for what in ["analog_in_states", "analog_out_states"] {
        let n = c.len(9, what)?;
        for _ in 0..n {
            c.u8(what)?;
            c.f32(what)?;
            c.f32(what)?;
        }
    }
    c.finish("ur_msgs/msg/IOStates")?;
    Ok(found)
}

/// `geometry_msgs/msg/WrenchStamped`: the stamp and force, torque (N, N·m).
pub fn wrench_stamped(bytes: &[u8]) -> Result<(Option<i64>, [f64; 6])> {
    let mut c = Cursor::new(bytes)?;
    let t = header(&mut c)?;
    let mut w = [0.0; 6];
    for (k, name) in ["force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z"].into_iter().enumerate() {
        w[k] = c.f64(name)?;
    }
    c.finish("geometry_msgs/msg/WrenchStamped")?;
    Ok((t, w))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint_state_bytes() -> Vec<u8> {
        let mut b = vec![0, 1, 0, 0];
        b.extend(5i32.to_le_bytes());
        b.extend(7u32.to_le_bytes());
        b.extend(1u32.to_le_bytes());
        b.push(0); // frame_id ""
        b.resize(4 + 16, 0); // the name count aligned to 4 (payload offset 16)
        b.extend(2u32.to_le_bytes());
        for n in ["j1", "j2"] {
            b.extend(3u32.to_le_bytes());
            b.extend(n.as_bytes());
            b.push(0);
            b.push(0); // pad to 4
        }
        b.extend(2u32.to_le_bytes()); // payload offset 40 after it: aligned for f64
        b.extend(0.5f64.to_le_bytes());
        b.extend((-1.25f64).to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b
    }

    #[test]
    fn joint_state_decodes_and_every_truncation_is_an_error() {
        let bytes = joint_state_bytes();
        let mut m = JointState::default();
        m.decode(&bytes).unwrap();
        assert_eq!(m.stamp, Some(5_000_000_007));
        assert_eq!((m.name(&bytes, 0), m.name(&bytes, 1)), ("j1", "j2"));
        assert_eq!(m.position, [0.5, -1.25]);
        for n in 0..bytes.len() - 8 {
            let mut m = JointState::default();
            assert!(m.decode(&bytes[..n]).is_err(), "{n} bytes");
        }
    }

    #[test]
    fn huge_declared_lengths_are_refused_before_allocating() {
        let mut b = vec![0, 1, 0, 0];
        b.extend(u32::MAX.to_le_bytes());
        let e = string_msg(&b).unwrap_err();
        assert!(e.what.contains("more than the message holds"), "{e:?}");
    }
}
