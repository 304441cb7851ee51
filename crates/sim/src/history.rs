//! What an engine carries from one step to the next beyond the state (on rapier: the contact
//! pairs, their warm-start impulses, the broad-phase tree and the islands), as bytes that a
//! snapshot saves and a restore puts back, so that a resumed run continues bit for bit.

/// FNV-1a (64 bit) of `bytes`, as 16 hex digits: the content hash of checkpoints, records and
/// engine histories.
pub fn fnv1a64(bytes: &[u8]) -> String {
    format!("{:016x}", fnv1a64_u64(bytes))
}

pub(crate) fn fnv1a64_u64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// An engine's history ([`crate::Simulation::history`]): opaque bytes, meaningful only to the
/// backend that wrote them and to a simulation built from the same robot, surroundings and
/// parameters. Saved as a string of hex digits.
#[derive(Clone, PartialEq, Eq)]
pub struct EngineHistory {
    pub(crate) bytes: Vec<u8>,
}

impl EngineHistory {
    /// The bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// A history from bytes (as [`Self::as_bytes`] gave them).
    pub fn from_bytes(bytes: Vec<u8>) -> Self {
        EngineHistory { bytes }
    }
}

impl std::fmt::Debug for EngineHistory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "EngineHistory({} bytes, fnv1a64 {})",
            self.bytes.len(),
            fnv1a64(&self.bytes)
        )
    }
}

impl serde::Serialize for EngineHistory {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        const HEX: &[u8; 16] = b"0123456789abcdef";
        let mut text = String::with_capacity(2 * self.bytes.len());
        for &b in &self.bytes {
            text.push(HEX[(b >> 4) as usize] as char);
            text.push(HEX[(b & 15) as usize] as char);
        }
        s.serialize_str(&text)
    }
}

impl<'de> serde::Deserialize<'de> for EngineHistory {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        let digit = |c: u8| match c {
            b'0'..=b'9' => Some(c - b'0'),
            b'a'..=b'f' => Some(c - b'a' + 10),
            _ => None,
        };
        let t = text.as_bytes();
        if t.len() % 2 != 0 {
            return Err(serde::de::Error::custom(format!(
                "engine history: {} hex digits, expected an even number",
                t.len()
            )));
        }
        let mut bytes = Vec::with_capacity(t.len() / 2);
        for (i, pair) in t.chunks(2).enumerate() {
            match (digit(pair[0]), digit(pair[1])) {
                (Some(h), Some(l)) => bytes.push(h << 4 | l),
                _ => {
                    return Err(serde::de::Error::custom(format!(
                        "engine history: character {} is not a lowercase hex digit",
                        2 * i + usize::from(digit(pair[0]).is_some())
                    )));
                }
            }
        }
        Ok(EngineHistory { bytes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trips_every_byte_and_refuses_bad_digits() {
        let h = EngineHistory::from_bytes((0..=255u8).collect());
        let text = serde_json::to_string(&h).unwrap();
        assert_eq!(&text[..7], "\"000102");
        let back: EngineHistory = serde_json::from_str(&text).unwrap();
        assert_eq!(back, h);
        let err = serde_json::from_str::<EngineHistory>("\"0g\"").unwrap_err();
        assert!(err.to_string().contains("character 1"), "{err}");
        assert!(serde_json::from_str::<EngineHistory>("\"abc\"").is_err());
    }
}
