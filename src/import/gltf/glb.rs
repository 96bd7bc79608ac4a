//! The GLB container: a 12-byte header, a JSON chunk and an optional BIN chunk.

use crate::import::{Fault, Result};

#[derive(Debug)]
/// The chunks of a GLB file.
pub(super) struct Glb<'a> {
    /// The JSON chunk.
    pub json: &'a [u8],
    /// The BIN chunk, where there is one.
    pub bin: Option<&'a [u8]>,
}

const JSON: u32 = 0x4E4F_534A;
const BIN: u32 = 0x004E_4942;

fn word(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB file into its chunks, checking every length against the real size.
pub(super) fn split(bytes: &[u8]) -> Result<Glb<'_>> {
    let header = |problem: String| Fault::new("GLB header", problem);
    let version =
        word(bytes, 4).ok_or_else(|| header(format!("truncated: {} bytes", bytes.len())))?;
    if version != 2 {
        return Err(header(format!("container version {version}, need 2")));
    }
    let length =
        word(bytes, 8).ok_or_else(|| header(format!("truncated: {} bytes", bytes.len())))? as usize;
    if length > bytes.len() {
        return Err(header(format!(
            "claims {length} bytes, but the file has {}",
            bytes.len()
        )));
    }
    let bytes = &bytes[..length];
    let mut chunks = Vec::new();
    let mut at = 12;
    while at < bytes.len() {
        let index = chunks.len();
        let place = || format!("GLB chunk {index}");
        let (Some(size), Some(kind)) = (word(bytes, at), word(bytes, at + 4)) else {
            return Err(Fault::new(place(), "truncated chunk header"));
        };
        let start = at + 8;
        let end = start
            .checked_add(size as usize)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| {
                Fault::new(
                    place(),
                    format!(
                        "claims {size} bytes, but only {} remain",
                        bytes.len().saturating_sub(start)
                    ),
                )
            })?;
        chunks.push((kind, &bytes[start..end]));
        // Chunks are padded to 4 bytes; a final unpadded chunk still ends the file.
        at = end.next_multiple_of(4);
    }
    match chunks.as_slice() {
        [] => Err(Fault::new("GLB", "no JSON chunk")),
        [(kind, _), ..] if *kind != JSON => Err(Fault::new(
            "GLB chunk 0",
            format!("type 0x{kind:08X}, the first chunk must be JSON"),
        )),
        [(_, json), rest @ ..] => Ok(Glb {
            json,
            bin: rest.iter().find(|(k, _)| *k == BIN).map(|(_, data)| *data),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend(0u32.to_le_bytes());
        let mut chunk = |kind: u32, data: &[u8]| {
            out.extend((data.len() as u32).to_le_bytes());
            out.extend(kind.to_le_bytes());
            out.extend(data);
            while !out.len().is_multiple_of(4) {
                out.push(0x20);
            }
        };
        chunk(JSON, json);
        if let Some(b) = bin {
            chunk(BIN, b);
        }
        let len = out.len() as u32;
        out[8..12].copy_from_slice(&len.to_le_bytes());
        out
    }

    #[test]
    fn splits_chunks() {
        let file = glb(b"{}", Some(&[1, 2, 3]));
        let g = split(&file).unwrap();
        assert_eq!(g.json, b"{}");
        assert_eq!(g.bin, Some(&[1u8, 2, 3][..]));
    }

    #[test]
    fn refuses_lying_lengths() {
        let mut file = glb(b"{}", None);
        file[12..16].copy_from_slice(&1000u32.to_le_bytes());
        assert!(split(&file)
            .unwrap_err()
            .problem
            .contains("claims 1000 bytes"));
        let mut file = glb(b"{}", None);
        file[8..12].copy_from_slice(&99999u32.to_le_bytes());
        assert!(split(&file)
            .unwrap_err()
            .problem
            .contains("claims 99999 bytes"));
        assert!(split(b"glTF\x02\0\0").is_err());
    }
}
