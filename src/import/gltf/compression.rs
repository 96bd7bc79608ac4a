//! meshoptimizer-compressed buffer views (`EXT_meshopt_compression` and its Khronos successor
//! `KHR_meshopt_compression`): each compressed view is decoded once, at load, so that every
//! accessor and image reader sees the plain bytes; fallback buffers are never read.
//!
//! The codecs are the reference library's, through the `meshopt` crate. It asserts its
//! preconditions only in debug builds, so every one of them (element sizes, counts, filters) is
//! checked here first; the bitstream itself the library checks, and a stream that does not
//! decode is refused. Owns the extension's JSON and its rules; knows nothing of accessors,
//! meshes or where the buffers' bytes come from.

use crate::import::{Fault, Result};
use bytemuck::Pod;
use serde::Deserialize;

const EXT: &str = "EXT_meshopt_compression";
const KHR: &str = "KHR_meshopt_compression";

/// Which of the two extensions compressed a view: EXT allows only version 0 of the attribute
/// codec and no COLOR filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Extension {
    Ext,
    Khr,
}

impl Extension {
    fn name(self) -> &'static str {
        match self {
            Extension::Ext => EXT,
            Extension::Khr => KHR,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "UPPERCASE")]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "UPPERCASE")]
enum Filter {
    #[default]
    None,
    Octahedral,
    Quaternion,
    Exponential,
    Color,
}

/// A bufferView's extension object: where the compressed bytes are and what they decode to.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
struct Compressed {
    buffer: usize,
    #[serde(default)]
    byte_offset: usize,
    byte_length: usize,
    byte_stride: usize,
    count: usize,
    mode: Mode,
    #[serde(default)]
    filter: Filter,
}

#[derive(Deserialize)]
struct BufferExtension {
    #[serde(default)]
    fallback: bool,
}

/// One extension object found on a view or buffer: which extension, and its JSON.
fn extension<'v>(
    place: &str,
    value: impl Fn(&str) -> Option<&'v serde_json::Value>,
) -> Result<Option<(Extension, &'v serde_json::Value)>> {
    match (value(EXT), value(KHR)) {
        (None, None) => Ok(None),
        (Some(v), None) => Ok(Some((Extension::Ext, v))),
        (None, Some(v)) => Ok(Some((Extension::Khr, v))),
        (Some(_), Some(_)) => Err(Fault::new(
            place,
            format!("uses both {EXT} and {KHR}, which exclude each other"),
        )),
    }
}

/// Every compressed view of a document, by view index.
pub(super) struct Views(Vec<Option<(Extension, Compressed)>>);

impl Views {
    /// Reads the extension object of every buffer view, refusing one that is malformed.
    pub(super) fn read(document: &gltf::Document) -> Result<Self> {
        document
            .views()
            .map(|view| {
                let place = format!("bufferViews[{}]", view.index());
                let Some((ext, json)) = extension(&place, |n| view.extension_value(n))? else {
                    return Ok(None);
                };
                let compressed = Compressed::deserialize(json)
                    .map_err(|e| Fault::new(format!("{place}.extensions.{}", ext.name()), e))?;
                Ok(Some((ext, compressed)))
            })
            .collect::<Result<_>>()
            .map(Views)
    }

    /// For each buffer, whether it is never read: marked as a `fallback`, or a placeholder
    /// (no uri, and not the GLB binary chunk) that only compressed views refer to.
    /// `glb_chunk`: the file has a GLB binary chunk, which buffer 0 without a uri refers to.
    pub(super) fn unread_buffers(
        &self,
        document: &gltf::Document,
        glb_chunk: bool,
    ) -> Result<Vec<bool>> {
        let mut fallback = Vec::new();
        for buffer in document.buffers() {
            let place = format!("buffers[{}]", buffer.index());
            let flag = match extension(&place, |n| buffer.extension_value(n))? {
                None => false,
                Some((ext, json)) => {
                    BufferExtension::deserialize(json)
                        .map_err(|e| Fault::new(format!("{place}.extensions.{}", ext.name()), e))?
                        .fallback
                }
            };
            fallback.push(flag);
        }
        let mut plain = vec![false; fallback.len()];
        let mut compressed = vec![false; fallback.len()];
        for view in document.views() {
            let b = view.buffer().index();
            if self.0[view.index()].is_some() {
                compressed[b] = true;
            } else if fallback[b] {
                return Err(Fault::new(
                    format!("bufferViews[{}]", view.index()),
                    format!("buffers[{b}] is a meshopt fallback buffer, but this view is not compressed"),
                ));
            } else {
                plain[b] = true;
            }
        }
        Ok(document
            .buffers()
            .map(|buffer| {
                let b = buffer.index();
                let no_data =
                    matches!(buffer.source(), gltf::buffer::Source::Bin) && !(glb_chunk && b == 0);
                fallback[b] || (no_data && compressed[b] && !plain[b])
            })
            .collect())
    }

    /// Decodes every compressed view from the loaded `buffers` (unread ones are empty), at
    /// most 64 times their size plus 256 MiB in all. Returns each view's bytes, `None` for a
    /// view that is not compressed.
    pub(super) fn decode(
        &self,
        document: &gltf::Document,
        buffers: &[Vec<u8>],
    ) -> Result<Vec<Option<Vec<u8>>>> {
        let loaded: u64 = buffers.iter().map(|b| b.len() as u64).sum();
        let budget = loaded.saturating_mul(64).saturating_add(256 << 20);
        let mut decoded_total = 0u64;
        document
            .views()
            .map(|view| {
                let Some((ext, compressed)) = &self.0[view.index()] else {
                    return Ok(None);
                };
                let place = format!("bufferViews[{}]", view.index());
                let fail = |problem: String| Fault::new(place.clone(), problem);
                let source = source_bytes(compressed, buffers, *ext).map_err(&fail)?;
                check(compressed, *ext, view.length()).map_err(&fail)?;
                let parent = view.buffer();
                if view.offset().checked_add(view.length()).is_none_or(|end| end > parent.length()) {
                    return Err(fail(format!(
                        "spans bytes {}..+{} of buffers[{}], which has {}",
                        view.offset(),
                        view.length(),
                        parent.index(),
                        parent.length()
                    )));
                }
                decoded_total += view.length() as u64;
                if decoded_total > budget {
                    return Err(fail(format!(
                        "compressed views would decode to more than {} MiB, far more than the file holds",
                        budget >> 20
                    )));
                }
                decode(source, compressed, *ext).map(Some).map_err(fail)
            })
            .collect()
    }
}

/// The compressed bytes, checked to lie in a buffer that holds data.
fn source_bytes<'b>(
    c: &Compressed,
    buffers: &'b [Vec<u8>],
    ext: Extension,
) -> std::result::Result<&'b [u8], String> {
    let name = ext.name();
    let data = buffers.get(c.buffer).ok_or_else(|| {
        format!(
            "{name} refers to buffers[{}], which does not exist ({} buffers)",
            c.buffer,
            buffers.len()
        )
    })?;
    c.byte_offset
        .checked_add(c.byte_length)
        .and_then(|end| data.get(c.byte_offset..end))
        .ok_or_else(|| {
            format!(
                "{name} data spans bytes {}..+{} of buffers[{}], which holds {} bytes{}",
                c.byte_offset,
                c.byte_length,
                c.buffer,
                data.len(),
                if data.is_empty() {
                    " (a fallback buffer cannot hold compressed data)"
                } else {
                    ""
                }
            )
        })
}

/// The elements of `stride` bytes each that the attribute codec can store in `length` bytes at
/// most: a header byte, a tail of at least max(stride, 24) bytes, and blocks of at most 256
/// elements that each take at least stride / 4 bytes.
fn max_attribute_elements(stride: usize, length: usize) -> usize {
    let block_elements = ((8192 / stride) & !15).min(256);
    let blocks = length.saturating_sub(1 + stride.max(24)) / (stride / 4);
    blocks.saturating_mul(block_elements)
}

/// Every rule of the extension on a view's layout, mode and filter, and every precondition
/// of the decoder, before anything is allocated.
fn check(c: &Compressed, ext: Extension, view_length: usize) -> std::result::Result<(), String> {
    let (name, stride, count) = (ext.name(), c.byte_stride, c.count);
    if stride.checked_mul(count) != Some(view_length) {
        return Err(format!(
            "byteLength {view_length} is not {name}'s byteStride {stride} × count {count}"
        ));
    }
    let filter_stride_ok = match c.filter {
        Filter::None => true,
        Filter::Octahedral | Filter::Color => stride == 4 || stride == 8,
        Filter::Quaternion => stride == 8,
        Filter::Exponential => stride.is_multiple_of(4),
    };
    match c.mode {
        Mode::Attributes => {
            if !stride.is_multiple_of(4) || !(4..=256).contains(&stride) {
                return Err(format!(
                    "{name} ATTRIBUTES need a byteStride that is a multiple of 4 from 4 to 256, not {stride}"
                ));
            }
            if c.filter == Filter::Color && ext == Extension::Ext {
                return Err(format!("{name} has no COLOR filter (only {KHR} does)"));
            }
            if !filter_stride_ok {
                return Err(format!(
                    "{name} filter {} cannot apply to a byteStride of {stride}",
                    json_name(c.filter)
                ));
            }
            let most = max_attribute_elements(stride, c.byte_length);
            if count > most {
                return Err(format!(
                    "{name} claims {count} elements of {stride} bytes, but {} compressed bytes hold at most {most}",
                    c.byte_length
                ));
            }
        }
        Mode::Triangles | Mode::Indices => {
            let mode = json_name(c.mode);
            if stride != 2 && stride != 4 {
                return Err(format!(
                    "{name} {mode} need a byteStride of 2 or 4, not {stride}"
                ));
            }
            if c.filter != Filter::None {
                return Err(format!("{name} {mode} cannot have a filter"));
            }
            if c.mode == Mode::Triangles && !count.is_multiple_of(3) {
                return Err(format!(
                    "{name} TRIANGLES count {count} is not a multiple of 3"
                ));
            }
            // Header, one byte per triangle or index at least, and the tail.
            let least = match c.mode {
                Mode::Triangles => (count / 3).checked_add(17),
                _ => count.checked_add(5),
            };
            if least.is_none_or(|least| c.byte_length < least) {
                return Err(format!(
                    "{name} {mode} of {count} indices need more than {} compressed bytes",
                    c.byte_length
                ));
            }
        }
    }
    Ok(())
}

/// A mode's or filter's name as the JSON writes it.
fn json_name(value: impl std::fmt::Debug) -> String {
    format!("{value:?}").to_uppercase()
}

/// What a meshoptimizer error code means.
fn codec_error(error: meshopt::Error) -> &'static str {
    match error {
        meshopt::Error::Native(-1) => "an unsupported format version",
        meshopt::Error::Native(-2) => "malformed or truncated",
        meshopt::Error::Native(-3) => "longer than its count of elements needs",
        _ => "not decodable",
    }
}

/// Decodes a checked view: the codec of its mode, then its filter.
fn decode(source: &[u8], c: &Compressed, ext: Extension) -> std::result::Result<Vec<u8>, String> {
    let name = ext.name();
    let fail = |mode: &str, e: meshopt::Error| {
        format!(
            "{name} {mode} data ({} bytes for {} elements of {} bytes) is {}",
            source.len(),
            c.count,
            c.byte_stride,
            codec_error(e)
        )
    };
    match c.mode {
        Mode::Attributes => {
            let version = meshopt::decode_vertex_version(source);
            if ext == Extension::Ext && version.is_some_and(|v| v != 0) {
                return Err(format!(
                    "{name} ATTRIBUTES data is in codec version {}, which only {KHR} allows",
                    version.unwrap_or_default()
                ));
            }
            let decoder = ATTRIBUTE_DECODERS[c.byte_stride / 4 - 1];
            let mut bytes = decoder(source, c.count).map_err(|e| fail("ATTRIBUTES", e))?;
            match (c.filter, c.byte_stride) {
                (Filter::None, _) => {}
                (Filter::Octahedral, 4) => filter(&mut bytes, meshopt::decode_filter_oct::<i8>),
                (Filter::Octahedral, _) => filter(&mut bytes, meshopt::decode_filter_oct::<i16>),
                (Filter::Quaternion, _) => filter(&mut bytes, meshopt::decode_filter_quat),
                (Filter::Exponential, _) => filter(&mut bytes, meshopt::decode_filter_exp::<1>),
                (Filter::Color, 4) => filter(&mut bytes, meshopt::decode_filter_color::<u8>),
                (Filter::Color, _) => filter(&mut bytes, meshopt::decode_filter_color::<u16>),
            }
            Ok(bytes)
        }
        Mode::Triangles | Mode::Indices => {
            let (mode, header) = match c.mode {
                Mode::Triangles => ("TRIANGLES", 0xe1),
                _ => ("INDICES", 0xd1),
            };
            if source.first() != Some(&header) {
                return Err(format!(
                    "{name} {mode} data must start with byte {header:#04x}, not {:#04x}",
                    source.first().copied().unwrap_or_default()
                ));
            }
            let count = c.count;
            let bytes = match (c.mode, c.byte_stride) {
                (Mode::Triangles, 2) => meshopt::decode_index_buffer::<u16>(source, count)
                    .map(|v| bytemuck::cast_slice(&v).to_vec()),
                (Mode::Triangles, _) => meshopt::decode_index_buffer::<u32>(source, count)
                    .map(|v| bytemuck::cast_slice(&v).to_vec()),
                (_, 2) => meshopt::decode_index_sequence::<u16>(source, count)
                    .map(|v| bytemuck::cast_slice(&v).to_vec()),
                _ => meshopt::decode_index_sequence::<u32>(source, count)
                    .map(|v| bytemuck::cast_slice(&v).to_vec()),
            };
            bytes.map_err(|e| fail(mode, e))
        }
    }
}

/// Runs a meshoptimizer filter over `bytes` seen as elements of `T` (filters, like the codecs,
/// read native integers: glTF's little-endian ones on the hosts marrow runs on).
fn filter<T: Pod>(bytes: &mut [u8], run: impl FnOnce(&mut [T])) {
    let mut items = vec![T::zeroed(); bytes.len() / std::mem::size_of::<T>()];
    bytemuck::cast_slice_mut::<T, u8>(&mut items).copy_from_slice(bytes);
    run(&mut items);
    bytes.copy_from_slice(bytemuck::cast_slice(&items));
}

/// One element of `S` bytes: the attribute codec's unit, whose size is the stride.
#[derive(Clone, Copy)]
struct Element<const S: usize>([u8; S]);

impl<const S: usize> Default for Element<S> {
    fn default() -> Self {
        Self([0; S])
    }
}

type AttributeDecoder = fn(&[u8], usize) -> std::result::Result<Vec<u8>, meshopt::Error>;

fn decode_attributes<const S: usize>(
    source: &[u8],
    count: usize,
) -> std::result::Result<Vec<u8>, meshopt::Error> {
    let elements = meshopt::decode_vertex_buffer::<Element<S>>(source, count)?;
    Ok(elements.iter().flat_map(|e| e.0).collect())
}

macro_rules! attribute_decoders {
    ($($stride:literal)+) => { [$(decode_attributes::<$stride> as AttributeDecoder),+] };
}

/// The attribute decoder for each stride the codec allows, `[stride / 4 - 1]`.
const ATTRIBUTE_DECODERS: [AttributeDecoder; 64] = attribute_decoders!(
    4 8 12 16 20 24 28 32 36 40 44 48 52 56 60 64 68 72 76 80 84 88 92 96 100 104 108 112 116
    120 124 128 132 136 140 144 148 152 156 160 164 168 172 176 180 184 188 192 196 200 204 208
    212 216 220 224 228 232 236 240 244 248 252 256
);

#[cfg(test)]
mod tests {
    use super::*;

    /// Little-endian u16 or u32 indices, by `stride`.
    fn indices_of(bytes: &[u8], stride: usize) -> Vec<u32> {
        match stride {
            2 => bytes
                .chunks(2)
                .map(|c| u16::from_le_bytes([c[0], c[1]]) as u32)
                .collect(),
            _ => bytes
                .chunks(4)
                .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        }
    }

    fn layout(mode: Mode, filter: Filter, stride: usize, count: usize, len: usize) -> Compressed {
        Compressed {
            buffer: 0,
            byte_offset: 0,
            byte_length: len,
            byte_stride: stride,
            count,
            mode,
            filter,
        }
    }

    /// Decodes `encoded` as a view of `count` elements of `stride` bytes, checked first.
    fn decoded(
        encoded: &[u8],
        mode: Mode,
        filter: Filter,
        stride: usize,
        count: usize,
        ext: Extension,
    ) -> std::result::Result<Vec<u8>, String> {
        let c = layout(mode, filter, stride, count, encoded.len());
        check(&c, ext, stride * count)?;
        decode(encoded, &c, ext)
    }

    /// `count` elements of `S` bytes that vary from element to element, and their encoding.
    fn attributes<const S: usize>(count: usize, version: i32) -> (Vec<u8>, Vec<u8>) {
        let elements: Vec<Element<S>> = (0..count)
            .map(|i| {
                Element(std::array::from_fn(|b| {
                    ((i * 7 + b * 13 + i / 5) % 251) as u8
                }))
            })
            .collect();
        let encoded = meshopt::encode_vertex_buffer_level(&elements, 2, Some(version)).unwrap();
        (elements.iter().flat_map(|e| e.0).collect(), encoded)
    }

    fn roundtrip<const S: usize>() {
        for (version, ext) in [
            (0, Extension::Ext),
            (0, Extension::Khr),
            (1, Extension::Khr),
        ] {
            let (plain, encoded) = attributes::<S>(700, version);
            let got = decoded(&encoded, Mode::Attributes, Filter::None, S, 700, ext).unwrap();
            assert_eq!(got, plain, "stride {S}, version {version}");
        }
        let (_, v1) = attributes::<S>(700, 1);
        let refused = decoded(&v1, Mode::Attributes, Filter::None, S, 700, Extension::Ext);
        assert!(refused.unwrap_err().contains("codec version 1"));
    }

    #[test]
    fn attributes_of_every_kind_of_stride_decode_as_encoded() {
        roundtrip::<4>();
        roundtrip::<12>();
        roundtrip::<20>();
        roundtrip::<64>();
        roundtrip::<136>();
        roundtrip::<256>();
        // Each decoder of the table takes its own stride's stream and no other: sixteen zero
        // elements in version 1 are a header, one block of control bytes saying "no deltas",
        // and the zero tail (baseline element, channel modes) padded to 24 bytes.
        let zeros = |stride: usize| {
            let tail = stride + stride / 4;
            let mut s = vec![0xa1];
            s.extend(vec![0b1010_1010; stride / 4]);
            s.extend(vec![0; tail.max(24)]);
            s
        };
        for (i, decoder) in ATTRIBUTE_DECODERS.iter().enumerate() {
            let stride = 4 * (i + 1);
            assert_eq!(decoder(&zeros(stride), 16).unwrap(), vec![0; 16 * stride]);
            assert!(decoder(&zeros(stride + 4), 16).is_err(), "stride {stride}");
        }
    }

    #[test]
    fn the_element_bound_admits_the_most_compressible_streams() {
        fn zeros<const S: usize>() {
            for version in [0, 1] {
                for count in [1, 16, 255, 256, 257, 5000, 100_000] {
                    let elements = vec![Element::<S>::default(); count];
                    let encoded =
                        meshopt::encode_vertex_buffer_level(&elements, 3, Some(version)).unwrap();
                    let most = max_attribute_elements(S, encoded.len());
                    assert!(
                        count <= most,
                        "stride {S} v{version}: {count} zero elements in {} bytes, bound {most}",
                        encoded.len()
                    );
                }
            }
        }
        zeros::<4>();
        zeros::<8>();
        zeros::<16>();
        zeros::<48>();
        zeros::<256>();
    }

    #[test]
    fn filters_decode_what_meshoptimizer_encoded() {
        let count = 300;
        let unit = |i: usize| {
            let v = glam::Vec3::new(
                (i as f32 * 0.37).sin(),
                (i as f32 * 0.11).cos(),
                0.3 - (i % 7) as f32 * 0.1,
            )
            .normalize();
            [v.x, v.y, v.z, if i.is_multiple_of(2) { 1.0 } else { -1.0 }]
        };
        let vectors: Vec<[f32; 4]> = (0..count).map(unit).collect();
        let encode = |bytes: &[u8], stride: usize| -> Vec<u8> {
            let elements: Vec<Vec<u8>> = bytes.chunks(stride).map(<[u8]>::to_vec).collect();
            match stride {
                4 => meshopt::encode_vertex_buffer_level(
                    &elements
                        .iter()
                        .map(|e| Element::<4>(e[..].try_into().unwrap()))
                        .collect::<Vec<_>>(),
                    2,
                    Some(0),
                ),
                8 => meshopt::encode_vertex_buffer_level(
                    &elements
                        .iter()
                        .map(|e| Element::<8>(e[..].try_into().unwrap()))
                        .collect::<Vec<_>>(),
                    2,
                    Some(0),
                ),
                _ => meshopt::encode_vertex_buffer_level(
                    &elements
                        .iter()
                        .map(|e| Element::<12>(e[..].try_into().unwrap()))
                        .collect::<Vec<_>>(),
                    2,
                    Some(0),
                ),
            }
            .unwrap()
        };
        let run = |bytes: Vec<u8>, stride: usize, filter: Filter, ext: Extension| -> Vec<u8> {
            let encoded = encode(&bytes, stride);
            decoded(&encoded, Mode::Attributes, filter, stride, count, ext).unwrap()
        };

        // Octahedral, 8 and 16 bits: unit vectors back within the encoding's precision, w kept.
        let oct8 = meshopt::encode_filter_oct::<i8>(&vectors, 8);
        let out = run(
            bytemuck::cast_slice(&oct8).to_vec(),
            4,
            Filter::Octahedral,
            Extension::Ext,
        );
        let out: &[[i8; 4]] = bytemuck::cast_slice(&out);
        for (got, want) in out.iter().zip(&vectors) {
            let v = glam::Vec3::new(got[0] as f32, got[1] as f32, got[2] as f32) / 127.0;
            assert!(
                (v - glam::Vec3::from_slice(want)).length() < 0.03,
                "{got:?} {want:?}"
            );
            assert_eq!(got[3] as f32 / 127.0, want[3]);
        }
        let oct16 = meshopt::encode_filter_oct::<i16>(&vectors, 16);
        let bytes: Vec<u8> = bytemuck::cast_slice(&oct16).to_vec();
        let out = run(bytes, 8, Filter::Octahedral, Extension::Khr);
        let out: Vec<[i16; 4]> = out.chunks(8).map(bytemuck::pod_read_unaligned).collect();
        for (got, want) in out.iter().zip(&vectors) {
            let v = glam::Vec3::new(got[0] as f32, got[1] as f32, got[2] as f32) / 32767.0;
            assert!(
                (v - glam::Vec3::from_slice(want)).length() < 2e-4,
                "{got:?} {want:?}"
            );
        }

        // Quaternion, 12 bits.
        let quats: Vec<[f32; 4]> = (0..count)
            .map(|i| {
                glam::Quat::from_euler(glam::EulerRot::XYZ, i as f32 * 0.1, 0.3, -(i as f32) * 0.05)
                    .to_array()
            })
            .collect();
        let encoded = meshopt::encode_filter_quat(&quats, 12);
        let out = run(
            bytemuck::cast_slice(&encoded).to_vec(),
            8,
            Filter::Quaternion,
            Extension::Ext,
        );
        let out: Vec<[i16; 4]> = out.chunks(8).map(bytemuck::pod_read_unaligned).collect();
        for (got, want) in out.iter().zip(&quats) {
            let q = glam::Vec4::new(got[0] as f32, got[1] as f32, got[2] as f32, got[3] as f32)
                / 32767.0;
            let want = glam::Vec4::from_array(*want);
            assert!(
                (q - want).length().min((q + want).length()) < 2e-3,
                "{q} {want}"
            );
        }

        // Exponential, 23-bit mantissas: the floats back to their mantissa's precision.
        let floats: Vec<[f32; 3]> = (0..count)
            .map(|i| {
                [
                    i as f32 * 0.25 - 30.0,
                    (i as f32).sqrt() * 1e-3,
                    1e5 / (1.0 + i as f32),
                ]
            })
            .collect();
        let encoded = meshopt::encode_filter_exp(&floats, 23, meshopt::EncodeExpMode::Separate);
        let out = run(
            bytemuck::cast_slice(&encoded).to_vec(),
            12,
            Filter::Exponential,
            Extension::Ext,
        );
        let out: Vec<[f32; 3]> = out.chunks(12).map(bytemuck::pod_read_unaligned).collect();
        for (got, want) in out.iter().zip(&floats) {
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() <= w.abs() * 2.0f32.powi(-22), "{g} {w}");
            }
        }

        // Color (KHR only), 8 bits.
        let colors: Vec<[f32; 4]> = (0..count)
            .map(|i| {
                [
                    (i % 17) as f32 / 16.0,
                    (i % 5) as f32 / 4.0,
                    0.5,
                    (i % 3) as f32 / 2.0,
                ]
            })
            .collect();
        let encoded = meshopt::encode_filter_color::<u8>(&colors, 8);
        let out = run(
            bytemuck::cast_slice(&encoded).to_vec(),
            4,
            Filter::Color,
            Extension::Khr,
        );
        for (got, want) in out.chunks(4).zip(&colors) {
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (*g as f32 / 255.0 - w).abs() <= 2.0 / 255.0,
                    "{got:?} {want:?}"
                );
            }
        }
        let ext_color = layout(Mode::Attributes, Filter::Color, 4, count, 100);
        assert!(check(&ext_color, Extension::Ext, 4 * count)
            .unwrap_err()
            .contains("no COLOR filter"));
    }

    /// Each triangle rotated to start at its smallest index: the triangle codec keeps
    /// triangles and their winding, not which corner comes first.
    fn rotated(indices: &[u32]) -> Vec<[u32; 3]> {
        indices
            .chunks(3)
            .map(|t| {
                let first = (0..3).min_by_key(|&k| t[k]).unwrap();
                [t[first], t[(first + 1) % 3], t[(first + 2) % 3]]
            })
            .collect()
    }

    #[test]
    fn triangles_and_index_sequences_decode_as_encoded() {
        let triangles: Vec<u32> = (0..600u32).flat_map(|t| [t, t + 1, t + 2]).collect();
        let encoded = meshopt::encode_index_buffer(&triangles, 602).unwrap();
        for (stride, ext) in [(2, Extension::Ext), (4, Extension::Khr)] {
            let got = decoded(
                &encoded,
                Mode::Triangles,
                Filter::None,
                stride,
                triangles.len(),
                ext,
            )
            .unwrap();
            let got = indices_of(&got, stride);
            assert_eq!(rotated(&got), rotated(&triangles));
        }
        let lines: Vec<u32> = (0..500u32).flat_map(|i| [i, (i * 37) % 500]).collect();
        let encoded = meshopt::encode_index_sequence(&lines, 500).unwrap();
        for stride in [2, 4] {
            let got = decoded(
                &encoded,
                Mode::Indices,
                Filter::None,
                stride,
                lines.len(),
                Extension::Ext,
            )
            .unwrap();
            let got = indices_of(&got, stride);
            assert_eq!(got, lines);
        }
    }

    #[test]
    fn malformed_streams_and_layouts_are_refused() {
        let (_, encoded) = attributes::<12>(500, 0);
        let refuse = |bytes: &[u8], mode, filter, stride, count| {
            decoded(bytes, mode, filter, stride, count, Extension::Ext).unwrap_err()
        };
        // Cut at every length: decoded or refused, never read out of bounds.
        for cut in 0..encoded.len() {
            let _ = decoded(
                &encoded[..cut],
                Mode::Attributes,
                Filter::None,
                12,
                500,
                Extension::Khr,
            );
        }
        assert!(refuse(
            &encoded[..encoded.len() - 20],
            Mode::Attributes,
            Filter::None,
            12,
            500
        )
        .contains("malformed or truncated"));
        let mut wrong_header = encoded.clone();
        wrong_header[0] = 0x55;
        assert!(
            refuse(&wrong_header, Mode::Attributes, Filter::None, 12, 500)
                .contains("unsupported format version")
        );
        // The wrong mode for the data, the wrong count, strides the codecs do not take.
        assert!(refuse(&encoded, Mode::Triangles, Filter::None, 4, 501)
            .contains("must start with byte 0xe1"));
        assert!(refuse(&encoded, Mode::Indices, Filter::None, 4, 100)
            .contains("must start with byte 0xd1"));
        assert!(refuse(&encoded, Mode::Attributes, Filter::None, 12, 400)
            .contains("longer than its count"));
        assert!(refuse(&encoded, Mode::Attributes, Filter::None, 10, 500).contains("multiple of 4"));
        assert!(refuse(&encoded, Mode::Attributes, Filter::None, 260, 500)
            .contains("multiple of 4 from 4 to 256"));
        assert!(
            refuse(&encoded, Mode::Triangles, Filter::None, 4, 500).contains("not a multiple of 3")
        );
        assert!(refuse(&encoded, Mode::Triangles, Filter::None, 8, 501)
            .contains("byteStride of 2 or 4"));
        assert!(refuse(&encoded, Mode::Indices, Filter::Exponential, 4, 10)
            .contains("cannot have a filter"));
        assert!(
            refuse(&encoded, Mode::Attributes, Filter::Octahedral, 12, 500)
                .contains("OCTAHEDRAL cannot apply")
        );
        assert!(
            refuse(&encoded, Mode::Attributes, Filter::Quaternion, 4, 500)
                .contains("QUATERNION cannot apply")
        );
        assert!(
            refuse(&encoded, Mode::Attributes, Filter::None, 12, 1 << 30).contains("hold at most")
        );
        let c = layout(Mode::Attributes, Filter::None, 12, 500, encoded.len());
        assert!(check(&c, Extension::Ext, 12 * 500 + 1)
            .unwrap_err()
            .contains("is not"));
        assert!(check(
            &layout(Mode::Attributes, Filter::None, usize::MAX, 3, 9),
            Extension::Khr,
            0
        )
        .is_err());
    }
}
