//! VTK XML with its arrays appended raw (docs/DESIGN.md, "ParaView output"):
//! each array's bytes once, little-endian, after the XML, each block led by
//! its length as a UInt64 (`header_type="UInt64"`); the XML names each
//! array's offset into that block. No XML crate: the tags are few and fixed.

use std::fmt::Write as _;

/// A number type VTK names.
pub trait Scalar: Copy {
    const NAME: &'static str;
    fn put(self, out: &mut Vec<u8>);
}

macro_rules! scalar {
    ($t:ty, $name:literal) => {
        impl Scalar for $t {
            const NAME: &'static str = $name;
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    };
}
scalar!(f32, "Float32");
scalar!(f64, "Float64");
scalar!(i32, "Int32");
scalar!(i64, "Int64");
scalar!(u32, "UInt32");
scalar!(u8, "UInt8");

/// The appended block and the XML that points into it.
#[derive(Default)]
pub struct Appended {
    pub data: Vec<u8>,
}

impl Appended {
    /// Appends `values` (`components` to a tuple) and returns its `<DataArray>` tag.
    pub fn array<T: Scalar>(
        &mut self,
        name: &str,
        components: usize,
        values: impl ExactSizeIterator<Item = T>,
    ) -> String {
        let offset = self.data.len();
        let bytes = values.len() * std::mem::size_of::<T>();
        self.data.extend_from_slice(&(bytes as u64).to_le_bytes());
        self.data.reserve(bytes);
        for v in values {
            v.put(&mut self.data);
        }
        format!(
            r#"<DataArray type="{}" Name="{name}" NumberOfComponents="{components}" format="appended" offset="{offset}"/>"#,
            T::NAME
        )
    }
}

/// A `<FieldData>` string array (VTK writes strings as their bytes, each
/// ended by a 0, in ascii as numbers).
pub fn strings(name: &str, values: &[String]) -> String {
    let mut codes = String::new();
    for v in values {
        for b in v.bytes().chain([0]) {
            let _ = write!(codes, "{b} ");
        }
    }
    format!(
        r#"<DataArray type="String" Name="{name}" NumberOfTuples="{}" format="ascii">{}</DataArray>"#,
        values.len(),
        codes.trim_end()
    )
}

/// The time a dataset stands for, as ParaView reads it from one file alone.
pub fn time_value(time: f64) -> String {
    format!(
        r#"<DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{time}</DataArray>"#
    )
}

/// The whole file: the XML `body` of a `kind` dataset, then the appended block.
pub fn file(kind: &str, body: &str, appended: &Appended) -> Vec<u8> {
    file_with(kind, "", body, appended)
}

/// [`file`] with `attributes` on the dataset's tag (an ImageData's extent).
pub fn file_with(kind: &str, attributes: &str, body: &str, appended: &Appended) -> Vec<u8> {
    let space = if attributes.is_empty() { "" } else { " " };
    let mut out = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<{kind}{space}{attributes}>\n{body}</{kind}>\n<AppendedData encoding=\"raw\">\n_"
    )
    .into_bytes();
    out.reserve(appended.data.len() + 32);
    out.extend_from_slice(&appended.data);
    out.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    out
}

/// Characters XML does not allow in an attribute, escaped.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_array_is_its_length_then_its_bytes_at_the_offset_named() {
        let mut a = Appended::default();
        let first = a.array("a", 1, [1u32, 2].into_iter());
        let second = a.array("b", 3, [0.5f32; 3].into_iter());
        assert!(first.contains(r#"offset="0""#), "{first}");
        // 8 bytes of length and 8 of data before the second.
        assert!(second.contains(r#"offset="16""#), "{second}");
        assert!(second.contains(r#"type="Float32""#), "{second}");
        assert_eq!(&a.data[..8], &8u64.to_le_bytes());
        assert_eq!(&a.data[8..12], &1u32.to_le_bytes());
        assert_eq!(&a.data[16..24], &12u64.to_le_bytes());
        assert_eq!(a.data.len(), 16 + 8 + 12);
    }

    #[test]
    fn strings_are_their_bytes_each_ended_by_zero() {
        let s = strings("names", &["ab".into(), "c".into()]);
        assert!(s.contains(r#"NumberOfTuples="2""#), "{s}");
        assert!(s.contains(">97 98 0 99 0<"), "{s}");
    }
}
