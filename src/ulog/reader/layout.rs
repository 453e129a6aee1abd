//! Message formats (`F` messages) and their flattened byte layout.
//!
//! A format is `name:type field;type field;...` where a type is a primitive (`uint8_t`,
//! `float`, ...), a primitive array (`float[4]`), or the name of another format, possibly as an
//! array (`esc_report[8]`). A record's bytes are the fields in order, packed without alignment;
//! fields named `_padding...` only take space. Flattening names the primitives of a record as
//! PX4's tools do: `q[0]` for array elements, `esc[1].rpm` for fields of nested formats.

use std::collections::BTreeMap;

/// Deepest nesting of formats inside formats that a layout follows (a cycle ends here).
const MAX_NESTING: usize = 16;
/// Prefix of the names of padding fields.
const PADDING_PREFIX: &str = "_padding";

/// A primitive ULog type (little endian, as in C).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Primitive {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    Bool,
    Char,
}

impl Primitive {
    /// The primitive of a ULog type name, `None` for a nested format's name.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "int8_t" => Self::I8,
            "uint8_t" => Self::U8,
            "int16_t" => Self::I16,
            "uint16_t" => Self::U16,
            "int32_t" => Self::I32,
            "uint32_t" => Self::U32,
            "int64_t" => Self::I64,
            "uint64_t" => Self::U64,
            "float" => Self::F32,
            "double" => Self::F64,
            "bool" => Self::Bool,
            "char" => Self::Char,
            _ => return None,
        })
    }

    /// Size in bytes.
    pub fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 | Self::Bool | Self::Char => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
        }
    }

    /// The value at the start of `b` (which holds at least [`Self::size`] bytes) as a number.
    pub fn to_f64(self, b: &[u8]) -> f64 {
        match self.decode(b) {
            Value::Int(v) => v as f64,
            Value::UInt(v) => v as f64,
            Value::Float(v) => v,
            Value::Bool(v) => f64::from(u8::from(v)),
            Value::Str(_) | Value::Array(_) => f64::NAN,
        }
    }

    /// The value at the start of `b` (which holds at least [`Self::size`] bytes).
    pub fn decode(self, b: &[u8]) -> Value {
        let a = |n: usize| -> [u8; 8] {
            let mut out = [0u8; 8];
            out[..n].copy_from_slice(&b[..n]);
            out
        };
        match self {
            Self::I8 => Value::Int(i64::from(b[0] as i8)),
            Self::U8 | Self::Char => Value::UInt(u64::from(b[0])),
            Self::Bool => Value::Bool(b[0] != 0),
            Self::I16 => Value::Int(i64::from(i16::from_le_bytes([b[0], b[1]]))),
            Self::U16 => Value::UInt(u64::from(u16::from_le_bytes([b[0], b[1]]))),
            Self::I32 => Value::Int(i64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            Self::U32 => Value::UInt(u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            Self::F32 => Value::Float(f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
            Self::I64 => Value::Int(i64::from_le_bytes(a(8))),
            Self::U64 => Value::UInt(u64::from_le_bytes(a(8))),
            Self::F64 => Value::Float(f64::from_le_bytes(a(8))),
        }
    }
}

/// A decoded info, multi-info or parameter value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Int(i64),
    UInt(u64),
    Float(f64),
    Bool(bool),
    /// A `char[N]` (without trailing NULs; invalid UTF-8 replaced).
    Str(String),
    /// Any other array.
    Array(Vec<Value>),
}

impl Value {
    /// The value as a number (`None` for strings and arrays).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Int(v) => Some(*v as f64),
            Self::UInt(v) => Some(*v as f64),
            Self::Float(v) => Some(*v),
            Self::Bool(v) => Some(f64::from(u8::from(*v))),
            Self::Str(_) | Self::Array(_) => None,
        }
    }

    /// The value as text (`None` unless it is a string).
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Self::Str(s) => Some(s),
            _ => None,
        }
    }
}

/// A type with an optional array length: `float[4]` is (`float`, `Some(4)`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TypeRef {
    pub name: String,
    pub array_len: Option<usize>,
}

impl TypeRef {
    /// Parses `type` or `type[N]`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let text = text.trim();
        match text.split_once('[') {
            None => Ok(Self { name: text.to_string(), array_len: None }),
            Some((name, rest)) => {
                let len = rest
                    .strip_suffix(']')
                    .and_then(|n| n.trim().parse::<usize>().ok())
                    .ok_or_else(|| format!("bad array type '{text}'"))?;
                Ok(Self { name: name.trim().to_string(), array_len: Some(len) })
            }
        }
    }

    /// Number of elements (1 for a scalar).
    pub fn count(&self) -> usize {
        self.array_len.unwrap_or(1)
    }
}

/// One field of a format.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldDef {
    pub ty: TypeRef,
    pub name: String,
}

impl FieldDef {
    /// Padding fields take space but carry no data.
    pub fn is_padding(&self) -> bool {
        self.name.starts_with(PADDING_PREFIX)
    }
}

/// A message format (`F`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Format {
    pub name: String,
    pub fields: Vec<FieldDef>,
}

impl Format {
    /// Parses `name:type field;type field;` (the final `;` optional).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (name, body) = text.split_once(':').ok_or_else(|| format!("format without ':' in '{text}'"))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(format!("format without a name in '{text}'"));
        }
        let fields = body
            .split(';')
            .map(str::trim)
            .filter(|f| !f.is_empty())
            .map(|f| {
                let (ty, field) = f.rsplit_once(' ').ok_or_else(|| format!("field '{f}' of {name} lacks a type"))?;
                Ok(FieldDef { ty: TypeRef::parse(ty)?, name: field.trim().to_string() })
            })
            .collect::<Result<_, String>>()?;
        Ok(Self { name: name.to_string(), fields })
    }
}

/// A primitive at a byte offset of a record, under its flattened name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FlatField {
    pub name: String,
    pub kind: Primitive,
    pub offset: usize,
}

/// The flattened layout of a format.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Layout {
    /// Every primitive, in record order (padding left out).
    pub fields: Vec<FlatField>,
    /// Full record size, bytes.
    pub size: usize,
    /// Size without the trailing padding, which writers may leave out of a record.
    pub min_size: usize,
}

impl Layout {
    /// The layout of format `name`, nested formats resolved from `formats`.
    pub fn of(formats: &BTreeMap<String, Format>, name: &str) -> Result<Self, String> {
        let mut layout = Self::default();
        layout.append(formats, name, "", 0)?;
        Ok(layout)
    }

    /// The field with flattened name `name`.
    pub fn field(&self, name: &str) -> Option<&FlatField> {
        self.fields.iter().find(|f| f.name == name)
    }

    fn append(
        &mut self,
        formats: &BTreeMap<String, Format>,
        name: &str,
        prefix: &str,
        depth: usize,
    ) -> Result<(), String> {
        if depth > MAX_NESTING {
            return Err(format!("format {name} nests deeper than {MAX_NESTING} levels (a cycle?)"));
        }
        let format = formats.get(name).ok_or_else(|| format!("unknown format '{name}'"))?;
        for field in &format.fields {
            let element = |i: usize| match field.ty.array_len {
                Some(_) => format!("{prefix}{}[{i}]", field.name),
                None => format!("{prefix}{}", field.name),
            };
            if field.is_padding() {
                let unit = match Primitive::from_name(&field.ty.name) {
                    Some(p) => p.size(),
                    None => {
                        let mut nested = Self::default();
                        nested.append(formats, &field.ty.name, "", depth + 1)?;
                        nested.size
                    }
                };
                self.size += unit * field.ty.count();
                continue;
            }
            for i in 0..field.ty.count() {
                match Primitive::from_name(&field.ty.name) {
                    Some(kind) => {
                        self.fields.push(FlatField { name: element(i), kind, offset: self.size });
                        self.size += kind.size();
                    }
                    None => self.append(formats, &field.ty.name, &format!("{}.", element(i)), depth + 1)?,
                }
            }
            if depth == 0 {
                self.min_size = self.size;
            }
        }
        Ok(())
    }
}
