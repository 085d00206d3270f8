//! The frames of the env-server protocol, version 1 (docs/ENV_PROTOCOL.md): what the service
//! sends and how it reads the replies. Little-endian throughout; nothing here touches a socket.

use serde::{Deserialize, Serialize};

/// The protocol version this client speaks.
pub const VERSION: u16 = 1;
/// The HELLO's first bytes.
pub const MAGIC: &[u8; 8] = b"CPPOENV\0";

/// Frame kinds, client to server.
pub mod kind {
    pub const HELLO: u8 = 0x01;
    pub const RESET: u8 = 0x02;
    pub const STEP: u8 = 0x03;
    pub const PING: u8 = 0x04;
    pub const CLOSE: u8 = 0x05;
    pub const SPEC: u8 = 0x81;
    pub const OBS: u8 = 0x82;
    pub const STEPPED: u8 = 0x83;
    pub const PONG: u8 = 0x84;
    pub const CLOSED: u8 = 0x85;
    pub const ERROR: u8 = 0xEE;
}

/// STEP's per-env autoreset byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Autoreset {
    /// Step only (certification continues an episode past the time limit).
    Never = 0,
    /// Reset unseeded after a step the env terminated or truncated itself.
    IfDone = 1,
    /// Reset unseeded after the step whatever happened (the service's time limit).
    Always = 2,
}

/// A space as the env server describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum WireSpace {
    /// The integers `0..n`.
    Discrete { n: u64 },
    /// An array of `shape`, bounded per value (bounds may be infinite: JSON has no infinity, so
    /// an infinite bound is written as the string `"inf"` or `"-inf"`).
    Box {
        /// numpy's dtype name, e.g. `float64`: the precision the env has (values travel as f32).
        dtype: String,
        shape: Vec<u32>,
        #[serde(with = "signed_infinity")]
        #[schema(value_type = Vec<serde_json::Value>)]
        low: Vec<f64>,
        #[serde(with = "signed_infinity")]
        #[schema(value_type = Vec<serde_json::Value>)]
        high: Vec<f64>,
    },
    /// A space the service does not support, as the server described it.
    Unsupported { description: String },
}

impl WireSpace {
    /// Values one element takes on the wire: the box's size, or 1 for a discrete index.
    pub fn wire_len(&self) -> usize {
        match self {
            WireSpace::Discrete { .. } | WireSpace::Unsupported { .. } => 1,
            WireSpace::Box { shape, .. } => shape
                .iter()
                .fold(1usize, |size, &d| size.saturating_mul(d as usize)),
        }
    }
}

/// What SPEC says of the env.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub version: u16,
    pub env_name: String,
    pub env_version: String,
    /// 0 when the env declares none.
    pub max_episode_steps: u32,
    pub observation: WireSpace,
    pub action: WireSpace,
    pub max_frame: u32,
}

/// A reply the protocol does not allow, or one that says the server failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("the server answered with an error ({code}): {message}")]
    Server { code: String, message: String },
    #[error("bad frame: {0}")]
    Malformed(String),
}

/// The name of an ERROR frame's code.
fn error_code(code: u16) -> String {
    match code {
        1 => "bad_frame".into(),
        2 => "version".into(),
        3 => "env_error".into(),
        4 => "make_failed".into(),
        5 => "unsupported".into(),
        other => format!("code {other}"),
    }
}

/// A frame's bytes: the length prefix, the kind, the payload.
pub struct FrameWriter {
    bytes: Vec<u8>,
}

impl FrameWriter {
    pub fn new(kind: u8) -> FrameWriter {
        let mut bytes = Vec::with_capacity(64);
        bytes.extend_from_slice(&[0; 4]);
        bytes.push(kind);
        FrameWriter { bytes }
    }

    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.bytes.push(v);
        self
    }

    pub fn u16(&mut self, v: u16) -> &mut Self {
        self.bytes.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.bytes.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn raw(&mut self, v: &[u8]) -> &mut Self {
        self.bytes.extend_from_slice(v);
        self
    }

    pub fn f32s(&mut self, values: &[f32]) -> &mut Self {
        self.bytes.reserve(values.len() * 4);
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        self
    }

    pub fn i64s(&mut self, values: impl IntoIterator<Item = i64>) -> &mut Self {
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        self
    }

    /// The finished frame, its length filled in.
    pub fn finish(mut self) -> Vec<u8> {
        let length = (self.bytes.len() - 4) as u32;
        self.bytes[..4].copy_from_slice(&length.to_le_bytes());
        self.bytes
    }
}

/// HELLO for `num_envs` envs (0: the SPEC only).
pub fn hello(num_envs: u32) -> Vec<u8> {
    let mut frame = FrameWriter::new(kind::HELLO);
    frame.raw(MAGIC).u16(VERSION).u32(num_envs);
    frame.finish()
}

/// Reads a payload front to back; every read past its end is a malformed frame.
pub struct Reader<'a> {
    bytes: &'a [u8],
    what: &'static str,
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8], what: &'static str) -> Reader<'a> {
        Reader { bytes, what }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        if self.bytes.len() < n {
            return Err(WireError::Malformed(format!(
                "{} is cut short ({} more bytes expected, {} left)",
                self.what,
                n,
                self.bytes.len()
            )));
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        let mut out = [0; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    pub fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.take(1)?[0])
    }

    pub fn u16(&mut self) -> Result<u16, WireError> {
        self.array().map(u16::from_le_bytes)
    }

    pub fn u32(&mut self) -> Result<u32, WireError> {
        self.array().map(u32::from_le_bytes)
    }

    pub fn i64(&mut self) -> Result<i64, WireError> {
        self.array().map(i64::from_le_bytes)
    }

    pub fn u64(&mut self) -> Result<u64, WireError> {
        self.array().map(u64::from_le_bytes)
    }

    pub fn string(&mut self) -> Result<String, WireError> {
        let len = self.u16()? as usize;
        let bytes = self.take(len)?;
        String::from_utf8(bytes.to_vec())
            .map_err(|_| WireError::Malformed(format!("{}: a string is not UTF-8", self.what)))
    }

    /// `out.len()` f32 values into `out`.
    pub fn f32s_into(&mut self, out: &mut [f32]) -> Result<(), WireError> {
        let bytes = self.take(out.len() * 4)?;
        for (v, chunk) in out.iter_mut().zip(bytes.chunks_exact(4)) {
            *v = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        }
        Ok(())
    }

    pub fn f64s(&mut self, n: usize) -> Result<Vec<f64>, WireError> {
        let bytes = self.take(n.checked_mul(8).ok_or_else(|| self.too_long())?)?;
        Ok(bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect())
    }

    /// Every byte left, for a parser of its own.
    pub fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.bytes)
    }

    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        self.take(n)
    }

    fn too_long(&self) -> WireError {
        WireError::Malformed(format!("{} declares an impossible length", self.what))
    }

    /// The payload must end here: bytes left over mean the server and client disagree on sizes.
    pub fn end(&self) -> Result<(), WireError> {
        if self.bytes.is_empty() {
            Ok(())
        } else {
            Err(WireError::Malformed(format!(
                "{} has {} bytes more than its spaces give (wrong shape?)",
                self.what,
                self.bytes.len()
            )))
        }
    }
}

/// A reply of kind `expected`, or the error the server sent instead.
pub fn expect_kind(kind: u8, payload: &[u8], expected: u8) -> Result<(), WireError> {
    if kind == expected {
        return Ok(());
    }
    if kind == self::kind::ERROR {
        let mut reader = Reader::new(payload, "ERROR");
        let code = reader.u16()?;
        let message = reader.string()?;
        return Err(WireError::Server {
            code: error_code(code),
            message,
        });
    }
    Err(WireError::Malformed(format!(
        "expected a frame of kind {expected:#04x}, got {kind:#04x}"
    )))
}

/// Largest Box (values per env) a SPEC may declare; the service's registration caps it further.
const MAX_SPACE_VALUES: u64 = 1 << 20;

fn space(reader: &mut Reader<'_>) -> Result<WireSpace, WireError> {
    match reader.u8()? {
        0 => {
            let n = reader.i64()?;
            if n < 1 {
                return Err(WireError::Malformed(format!(
                    "a Discrete space of n = {n} (n must be at least 1)"
                )));
            }
            Ok(WireSpace::Discrete { n: n as u64 })
        }
        1 => {
            let dtype = reader.string()?;
            let ndim = reader.u8()? as usize;
            let shape = (0..ndim)
                .map(|_| reader.u32())
                .collect::<Result<Vec<_>, _>>()?;
            let size = shape
                .iter()
                .try_fold(1u64, |size, &d| size.checked_mul(u64::from(d)))
                .unwrap_or(u64::MAX);
            if size > MAX_SPACE_VALUES {
                return Err(WireError::Malformed(format!(
                    "a Box of shape {shape:?} has {size} values, more than {MAX_SPACE_VALUES}"
                )));
            }
            let low = reader.f64s(size as usize)?;
            let high = reader.f64s(size as usize)?;
            if low.iter().chain(&high).any(|v| v.is_nan()) {
                return Err(WireError::Malformed("a Box bound is NaN".into()));
            }
            Ok(WireSpace::Box {
                dtype,
                shape,
                low,
                high,
            })
        }
        255 => Ok(WireSpace::Unsupported {
            description: reader.string()?,
        }),
        tag => Err(WireError::Malformed(format!("unknown space tag {tag}"))),
    }
}

/// Parses a SPEC payload.
pub fn spec(payload: &[u8]) -> Result<Spec, WireError> {
    let mut reader = Reader::new(payload, "SPEC");
    let version = reader.u16()?;
    let spec = Spec {
        version,
        env_name: reader.string()?,
        env_version: reader.string()?,
        max_episode_steps: reader.u32()?,
        observation: space(&mut reader)?,
        action: space(&mut reader)?,
        max_frame: reader.u32()?,
    };
    reader.end()?;
    Ok(spec)
}

/// Serde for bounds that may be infinite: JSON has no infinity, so one is written as the
/// string `"inf"` or `"-inf"` (numpy's and Gymnasium's spelling) and read back from it.
mod signed_infinity {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Bound {
        Finite(f64),
        Infinite(String),
    }

    pub fn serialize<S: Serializer>(values: &[f64], s: S) -> Result<S::Ok, S::Error> {
        values
            .iter()
            .map(|&v| match v {
                v if v.is_finite() => Bound::Finite(v),
                v if v > 0.0 => Bound::Infinite("inf".into()),
                _ => Bound::Infinite("-inf".into()),
            })
            .collect::<Vec<_>>()
            .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Bound>::deserialize(d)?
            .into_iter()
            .map(|b| match b {
                Bound::Finite(v) => Ok(v),
                Bound::Infinite(s) if s == "inf" => Ok(f64::INFINITY),
                Bound::Infinite(s) if s == "-inf" => Ok(f64::NEG_INFINITY),
                Bound::Infinite(s) => Err(serde::de::Error::custom(format!(
                    "a bound is a number, \"inf\" or \"-inf\", not \"{s}\""
                ))),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec_frame(observation: &[u8], action: &[u8]) -> Vec<u8> {
        let mut frame = FrameWriter::new(kind::SPEC);
        frame
            .u16(1)
            .u16(4)
            .raw(b"Toy0")
            .u16(3)
            .raw(b"1.0")
            .u32(200)
            .raw(observation)
            .raw(action)
            .u32(1 << 20);
        frame.finish()
    }

    fn boxed(shape: &[u32], low: f64, high: f64) -> Vec<u8> {
        let mut frame = FrameWriter::new(0);
        frame.u8(1).u16(7).raw(b"float64").u8(shape.len() as u8);
        for &d in shape {
            frame.u32(d);
        }
        let size: u32 = shape.iter().product();
        for _ in 0..size {
            frame.raw(&low.to_le_bytes());
        }
        for _ in 0..size {
            frame.raw(&high.to_le_bytes());
        }
        frame.finish()[5..].to_vec()
    }

    #[test]
    fn a_spec_frame_round_trips_its_spaces() {
        let frame = spec_frame(&boxed(&[2, 3], f64::NEG_INFINITY, f64::INFINITY), &{
            let mut d = vec![0u8];
            d.extend_from_slice(&3i64.to_le_bytes());
            d
        });
        let length = u32::from_le_bytes([frame[0], frame[1], frame[2], frame[3]]) as usize;
        assert_eq!(length, frame.len() - 4);
        assert_eq!(frame[4], kind::SPEC);
        let parsed = spec(&frame[5..]).unwrap();
        assert_eq!(parsed.env_name, "Toy0");
        assert_eq!(parsed.max_episode_steps, 200);
        assert_eq!(parsed.observation.wire_len(), 6);
        assert_eq!(parsed.action, WireSpace::Discrete { n: 3 });
        let json = serde_json::to_value(&parsed.observation).unwrap();
        assert_eq!(json["low"][0], "-inf");
        let back: WireSpace = serde_json::from_value(json).unwrap();
        assert_eq!(back, parsed.observation);
    }

    #[test]
    fn a_cut_or_padded_spec_is_malformed_and_says_so() {
        let frame = spec_frame(&boxed(&[2], -1.0, 1.0), &boxed(&[1], -2.0, 2.0));
        let cut = spec(&frame[5..frame.len() - 1]).unwrap_err();
        assert!(cut.to_string().contains("SPEC is cut short"), "{cut}");
        let mut padded = frame[5..].to_vec();
        padded.push(0);
        let padded = spec(&padded).unwrap_err();
        assert!(padded.to_string().contains("1 bytes more"), "{padded}");
    }

    #[test]
    fn an_error_frame_is_the_servers_words_with_the_codes_name() {
        let mut frame = FrameWriter::new(kind::ERROR);
        frame.u16(2).u16(13).raw(b"speaks 2 only");
        let frame = frame.finish();
        let e = expect_kind(frame[4], &frame[5..], kind::SPEC).unwrap_err();
        assert_eq!(
            e,
            WireError::Server {
                code: "version".into(),
                message: "speaks 2 only".into()
            }
        );
    }

    #[test]
    fn a_nan_bound_or_an_empty_discrete_is_refused() {
        let frame = spec_frame(&boxed(&[1], f64::NAN, 1.0), &boxed(&[1], -1.0, 1.0));
        assert!(spec(&frame[5..]).unwrap_err().to_string().contains("NaN"));
        let mut empty = vec![0u8];
        empty.extend_from_slice(&0i64.to_le_bytes());
        let frame = spec_frame(&boxed(&[1], -1.0, 1.0), &empty);
        assert!(spec(&frame[5..]).unwrap_err().to_string().contains("n = 0"));
    }
}
