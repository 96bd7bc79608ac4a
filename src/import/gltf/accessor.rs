//! Reading accessors: every offset, stride and count is checked against the real buffer before
//! anything is allocated from it, each use accepts only its encodings (wider for mesh
//! attributes under `KHR_mesh_quantization`), normalised integers are decoded, sparse
//! substitutions applied, and floats are required to be finite.

use super::source::Buffers;
use crate::import::{Fault, Result};
use gltf::accessor::{DataType, Dimensions};
use gltf::Accessor;
use std::cell::Cell;

/// `place (accessors[i])`: where an accessor's data is used, and which accessor it is.
pub(super) fn accessor_place(place: &str, accessor: &Accessor) -> String {
    format!("{place} (accessors[{}])", accessor.index())
}

/// Elements an accessor without a buffer view (all zeros, maybe sparse) may claim.
const MAX_ZERO_FILLED: usize = 1 << 24;

/// Which component encodings a use of an accessor accepts. The mesh attributes widen with
/// `KHR_mesh_quantization` (its tables for mesh and morph target attributes); without it they
/// accept what core glTF 2.0 does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Accept {
    /// 32-bit floats only.
    Float,
    /// Floats, or unsigned normalised bytes and shorts.
    FloatOrUnorm,
    /// Floats, or signed or unsigned normalised bytes and shorts.
    FloatOrNorm,
    /// Unsigned bytes or shorts, not normalised.
    SmallUint,
    /// Unsigned bytes, shorts or ints, not normalised.
    Uint,
    /// `POSITION`: floats; quantized, also bytes and shorts, signed or not, normalised or not.
    Position,
    /// `NORMAL` and `TANGENT`, and their morph target deltas: floats; quantized, also
    /// normalised signed bytes and shorts.
    Direction,
    /// `TEXCOORD_n`: floats or unsigned normalised bytes and shorts; quantized, also bytes and
    /// shorts, signed or not, normalised or not.
    TexCoord,
    /// Morph target `POSITION` deltas: floats; quantized, also signed bytes and shorts,
    /// normalised or not.
    PositionDelta,
}

impl Accept {
    /// Whether an accessor of `ty` (`normalized` or not) is accepted, `quantized` saying
    /// whether the document uses `KHR_mesh_quantization`.
    fn allows(self, ty: DataType, normalized: bool, quantized: bool) -> bool {
        use DataType::*;
        let small = matches!(ty, I8 | U8 | I16 | U16);
        let signed_small = matches!(ty, I8 | I16);
        match self {
            Accept::Float => ty == F32,
            Accept::FloatOrUnorm => ty == F32 || (normalized && matches!(ty, U8 | U16)),
            Accept::FloatOrNorm => ty == F32 || (normalized && small),
            Accept::SmallUint => !normalized && matches!(ty, U8 | U16),
            Accept::Uint => !normalized && matches!(ty, U8 | U16 | U32),
            Accept::Position => ty == F32 || (quantized && small),
            Accept::Direction => ty == F32 || (quantized && normalized && signed_small),
            Accept::TexCoord => {
                Accept::FloatOrUnorm.allows(ty, normalized, quantized) || (quantized && small)
            }
            Accept::PositionDelta => ty == F32 || (quantized && signed_small),
        }
    }

    fn describe(self, quantized: bool) -> &'static str {
        match self {
            Accept::Position | Accept::TexCoord if quantized => {
                "FLOAT, or BYTE/UNSIGNED_BYTE/SHORT/UNSIGNED_SHORT normalized or not"
            }
            Accept::Direction if quantized => "FLOAT or normalized BYTE/SHORT",
            Accept::PositionDelta if quantized => "FLOAT, or BYTE/SHORT normalized or not",
            Accept::Float | Accept::Position | Accept::Direction | Accept::PositionDelta => "FLOAT",
            Accept::FloatOrUnorm | Accept::TexCoord => {
                "FLOAT or normalized UNSIGNED_BYTE/UNSIGNED_SHORT"
            }
            Accept::FloatOrNorm => "FLOAT or normalized BYTE/UNSIGNED_BYTE/SHORT/UNSIGNED_SHORT",
            Accept::SmallUint => "UNSIGNED_BYTE or UNSIGNED_SHORT",
            Accept::Uint => "UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
        }
    }
}

fn type_name(ty: DataType) -> &'static str {
    match ty {
        DataType::I8 => "BYTE",
        DataType::U8 => "UNSIGNED_BYTE",
        DataType::I16 => "SHORT",
        DataType::U16 => "UNSIGNED_SHORT",
        DataType::U32 => "UNSIGNED_INT",
        DataType::F32 => "FLOAT",
    }
}

fn dimensions_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

fn width(d: Dimensions) -> usize {
    d.multiplicity()
}

/// Decodes one component as f64 (exact for every glTF component type).
#[inline]
fn component(bytes: &[u8], ty: DataType, normalized: bool) -> f64 {
    let raw = match ty {
        DataType::I8 => bytes[0] as i8 as f64,
        DataType::U8 => bytes[0] as f64,
        DataType::I16 => i16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        DataType::U16 => u16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
    };
    if !normalized {
        return raw;
    }
    match ty {
        DataType::I8 => (raw / 127.0).max(-1.0),
        DataType::U8 => raw / 255.0,
        DataType::I16 => (raw / 32767.0).max(-1.0),
        DataType::U16 => raw / 65535.0,
        _ => raw,
    }
}

/// The buffers of one document, whether it uses `KHR_mesh_quantization`, and a running total
/// of decoded bytes so that a file cannot make the importer allocate without bound by referring
/// to the same data again and again.
pub(super) struct Data<'a> {
    buffers: &'a Buffers,
    quantized: bool,
    decoded: Cell<u64>,
    budget: u64,
}

impl<'a> Data<'a> {
    /// Reads from `buffers`, decoding at most 64 times their size (plus 256 MiB) in all;
    /// `quantized`: the document uses `KHR_mesh_quantization`, which widens what the mesh
    /// attributes accept ([`Accept`]).
    pub(super) fn new(buffers: &'a Buffers, quantized: bool) -> Self {
        let total = buffers.total_len();
        Self {
            buffers,
            quantized,
            decoded: Cell::new(0),
            budget: total.saturating_mul(64).saturating_add(256 << 20),
        }
    }

    /// The bytes of a buffer view (decoded, if it is compressed), checked against its
    /// buffer's real data.
    fn view_bytes(&self, view: &gltf::buffer::View, place: &str) -> Result<&'a [u8]> {
        let buffer = view.buffer();
        let declared = buffer.length();
        let end = view.offset().checked_add(view.length());
        match self.buffers.view(view) {
            Some(bytes) if end.is_some_and(|end| end <= declared) => Ok(bytes),
            _ => Err(Fault::new(
                place,
                format!(
                    "bufferViews[{}] spans bytes {}..+{} of buffers[{}], which has {declared}",
                    view.index(),
                    view.offset(),
                    view.length(),
                    buffer.index()
                ),
            )),
        }
    }

    fn charge(&self, bytes: u64, place: &str) -> Result<()> {
        let total = self.decoded.get().saturating_add(bytes);
        if total > self.budget {
            return Err(Fault::new(
                place,
                format!(
                    "decoded data would exceed {} MiB, far more than the file holds",
                    self.budget >> 20
                ),
            ));
        }
        self.decoded.set(total);
        Ok(())
    }

    /// Reads `accessor` as `N` components per element, converted by `convert`.
    fn read<const N: usize, T: Copy + Default>(
        &self,
        accessor: &Accessor,
        place: &str,
        dims: Dimensions,
        accept: Accept,
        convert: impl Fn(f64) -> T,
    ) -> Result<Vec<[T; N]>> {
        debug_assert_eq!(width(dims), N);
        let place = accessor_place(place, accessor);
        let fail = |problem: String| Fault::new(place.clone(), problem);
        let ty = accessor.data_type();
        let normalized = accessor.normalized();
        if accessor.dimensions() != dims || !accept.allows(ty, normalized, self.quantized) {
            let widened = !self.quantized
                && !accept.allows(ty, normalized, false)
                && accept.allows(ty, normalized, true);
            let hint = if widened {
                " (KHR_mesh_quantization allows it, but the file does not use that extension)"
            } else {
                ""
            };
            return Err(fail(format!(
                "is {} of {}{}, need {} of {}{hint}",
                dimensions_name(accessor.dimensions()),
                if normalized { "normalized " } else { "" },
                type_name(ty),
                dimensions_name(dims),
                accept.describe(self.quantized)
            )));
        }
        let count = accessor.count();
        let size = ty.size();
        let element = size * N;
        let mut out: Vec<[T; N]>;
        match accessor.view() {
            Some(view) => {
                let bytes = self.view_bytes(&view, &place)?;
                let stride = view.stride().unwrap_or(element);
                if stride < element {
                    return Err(fail(format!(
                        "byteStride {stride} is smaller than one element ({element} bytes)"
                    )));
                }
                if count > 0 {
                    let end = (count as u64 - 1)
                        .checked_mul(stride as u64)
                        .and_then(|x| x.checked_add(accessor.offset() as u64))
                        .and_then(|x| x.checked_add(element as u64));
                    if end.is_none_or(|end| end > bytes.len() as u64) {
                        return Err(fail(format!(
                            "{count} elements of {element} bytes (stride {stride}, offset {}) do not fit in bufferViews[{}] ({} bytes)",
                            accessor.offset(),
                            view.index(),
                            bytes.len()
                        )));
                    }
                }
                self.charge((count * N * std::mem::size_of::<T>()) as u64, &place)?;
                out = Vec::with_capacity(count);
                for i in 0..count {
                    let at = accessor.offset() + i * stride;
                    let mut e = [T::default(); N];
                    for (c, slot) in e.iter_mut().enumerate() {
                        *slot = convert(component(&bytes[at + c * size..], ty, normalized));
                    }
                    out.push(e);
                }
            }
            None => {
                if count > MAX_ZERO_FILLED {
                    return Err(fail(format!(
                        "claims {count} elements with no bufferView (at most {MAX_ZERO_FILLED})"
                    )));
                }
                self.charge((count * N * std::mem::size_of::<T>()) as u64, &place)?;
                out = vec![[convert(0.0); N]; count];
            }
        }
        if let Some(sparse) = accessor.sparse() {
            let n = sparse.count();
            if n > count {
                return Err(fail(format!(
                    "sparse count {n} exceeds the accessor's {count}"
                )));
            }
            let indices = sparse.indices();
            let index_ty = match indices.index_type() {
                gltf::accessor::sparse::IndexType::U8 => DataType::U8,
                gltf::accessor::sparse::IndexType::U16 => DataType::U16,
                gltf::accessor::sparse::IndexType::U32 => DataType::U32,
            };
            let index_bytes = self.view_bytes(&indices.view(), &place)?;
            let values = sparse.values();
            let value_bytes = self.view_bytes(&values.view(), &place)?;
            let fits = |offset: usize, len: usize, each: usize| {
                (n as u64)
                    .checked_mul(each as u64)
                    .and_then(|x| x.checked_add(offset as u64))
                    .is_some_and(|end| end <= len as u64)
            };
            if !fits(indices.offset(), index_bytes.len(), index_ty.size()) {
                return Err(fail(format!(
                    "{n} sparse indices do not fit in their bufferView"
                )));
            }
            if !fits(values.offset(), value_bytes.len(), element) {
                return Err(fail(format!(
                    "{n} sparse values do not fit in their bufferView"
                )));
            }
            let mut previous: Option<usize> = None;
            for s in 0..n {
                let at = indices.offset() + s * index_ty.size();
                let target = component(&index_bytes[at..], index_ty, false) as usize;
                if target >= count || previous.is_some_and(|p| target <= p) {
                    return Err(fail(format!(
                        "sparse index {s} is {target}: indices must increase and stay below {count}"
                    )));
                }
                previous = Some(target);
                let at = values.offset() + s * element;
                for c in 0..N {
                    out[target][c] =
                        convert(component(&value_bytes[at + c * size..], ty, normalized));
                }
            }
        }
        Ok(out)
    }

    /// Reads floats and refuses NaN and infinities.
    pub(super) fn floats<const N: usize>(
        &self,
        accessor: &Accessor,
        place: &str,
        dims: Dimensions,
        accept: Accept,
    ) -> Result<Vec<[f32; N]>> {
        let values = self.read::<N, f32>(accessor, place, dims, accept, |x| x as f32)?;
        if let Some((i, e)) = values
            .iter()
            .enumerate()
            .find(|(_, e)| e.iter().any(|x| !x.is_finite()))
        {
            return Err(Fault::new(
                accessor_place(place, accessor),
                format!("element {i} is not finite: {e:?}"),
            ));
        }
        Ok(values)
    }

    /// Reads integers (indices, joints) as `u32`.
    pub(super) fn uints<const N: usize>(
        &self,
        accessor: &Accessor,
        place: &str,
        dims: Dimensions,
        accept: Accept,
    ) -> Result<Vec<[u32; N]>> {
        self.read::<N, u32>(accessor, place, dims, accept, |x| x as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every encoding `accept` allows, written as the KHR_mesh_quantization tables write them.
    fn allowed(accept: Accept, quantized: bool) -> Vec<String> {
        use DataType::*;
        let mut out = Vec::new();
        for ty in [F32, I8, U8, I16, U16, U32] {
            for normalized in [false, true] {
                if ty == F32 && normalized {
                    continue;
                }
                if accept.allows(ty, normalized, quantized) {
                    let n = if normalized { " normalized" } else { "" };
                    out.push(format!("{}{n}", type_name(ty)));
                }
            }
        }
        out
    }

    #[test]
    fn mesh_attributes_accept_the_quantization_tables_only_when_the_extension_is_used() {
        let every_small = [
            "FLOAT",
            "BYTE",
            "BYTE normalized",
            "UNSIGNED_BYTE",
            "UNSIGNED_BYTE normalized",
            "SHORT",
            "SHORT normalized",
            "UNSIGNED_SHORT",
            "UNSIGNED_SHORT normalized",
        ];
        let direction = ["FLOAT", "BYTE normalized", "SHORT normalized"];
        let delta = [
            "FLOAT",
            "BYTE",
            "BYTE normalized",
            "SHORT",
            "SHORT normalized",
        ];
        assert_eq!(allowed(Accept::Position, true), every_small);
        assert_eq!(allowed(Accept::TexCoord, true), every_small);
        assert_eq!(allowed(Accept::Direction, true), direction);
        assert_eq!(allowed(Accept::PositionDelta, true), delta);

        for core_float in [Accept::Position, Accept::Direction, Accept::PositionDelta] {
            assert_eq!(allowed(core_float, false), ["FLOAT"]);
        }
        assert_eq!(
            allowed(Accept::TexCoord, false),
            [
                "FLOAT",
                "UNSIGNED_BYTE normalized",
                "UNSIGNED_SHORT normalized"
            ]
        );
        // The extension widens mesh attributes only.
        for other in [
            Accept::Float,
            Accept::FloatOrUnorm,
            Accept::FloatOrNorm,
            Accept::SmallUint,
            Accept::Uint,
        ] {
            assert_eq!(allowed(other, true), allowed(other, false), "{other:?}");
        }
    }

    #[test]
    fn integers_decode_as_the_quantization_equations_say() {
        assert_eq!(component(&[0x81], DataType::I8, true), -1.0);
        assert_eq!(component(&[0x80], DataType::I8, true), -1.0);
        assert_eq!(component(&[0x7f], DataType::I8, true), 1.0);
        assert_eq!(component(&[0x80], DataType::I8, false), -128.0);
        assert_eq!(component(&[0x00, 0x80], DataType::I16, true), -1.0);
        assert_eq!(component(&[0xff, 0x7f], DataType::I16, true), 1.0);
        assert_eq!(component(&[0x00, 0x80], DataType::I16, false), -32768.0);
        assert_eq!(component(&[0xff, 0xff], DataType::U16, true), 1.0);
        assert_eq!(component(&[0xff, 0xff], DataType::U16, false), 65535.0);
        assert_eq!(component(&[51], DataType::U8, true), 0.2);
    }
}
