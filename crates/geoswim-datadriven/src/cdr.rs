//! A dynamic decoder (and a small encoder) for ROS 2 CDR messages.
//!
//! A message is a 4-byte encapsulation header followed by the payload:
//! `00 01` = CDR_LE, `00 00` = CDR_BE (plain XCDR1), `00 06`/`00 07` = plain XCDR2
//! (BE/LE, alignment capped at 4). Parameter-list and delimited encodings are
//! refused. Alignment is relative to the first byte after the header.
//!
//! Two ways to decode, both driven by a [`CompiledType`] built from a parsed
//! [`MessageSchema`]:
//! - [`decode_value`] gives a generic [`Value`] tree (tests, debugging, small messages);
//! - [`Plan`] is the fast path: it is compiled once per channel for the field
//!   paths a reader needs, skips everything else, and hands the values to a
//!   [`Sink`] without allocating.
//!
//! Every read past the end is an `Err` ([`CdrError`]) naming the byte offset
//! (counted from the start of the message, header included) and the field path,
//! e.g. `markers[3].translation.x at byte 120`. Sequence counts are checked
//! against the bytes left before anything is allocated.

use std::collections::HashMap;
use std::fmt;
use std::sync::Arc;

use crate::ros2msg::{ArrayKind, BaseType, MessageSchema, Primitive, SchemaError};

/// A decoding error: where (byte offset in the message, field path) and what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrError {
    /// Byte offset from the start of the message (the encapsulation header is bytes 0–3).
    pub offset: usize,
    /// Field path, e.g. `markers[3].translation.x` (empty for the header).
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "at byte {}: {}", self.offset, self.message)
        } else {
            write!(f, "{} at byte {}: {}", self.path, self.offset, self.message)
        }
    }
}

impl std::error::Error for CdrError {}

/// The encapsulation of a CDR message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Encapsulation {
    /// Big-endian payload.
    pub big_endian: bool,
    /// Largest alignment (8 for XCDR1, 4 for XCDR2).
    pub max_align: usize,
}

/// Read the 4-byte encapsulation header.
pub fn encapsulation(data: &[u8]) -> Result<Encapsulation, CdrError> {
    let err = |message: String| CdrError {
        offset: 0,
        path: String::new(),
        message,
    };
    if data.len() < 4 {
        return Err(err(format!(
            "message of {} bytes is shorter than the 4-byte CDR encapsulation header",
            data.len()
        )));
    }
    let id = u16::from_be_bytes([data[0], data[1]]);
    match id {
        0x0000 => Ok(Encapsulation {
            big_endian: true,
            max_align: 8,
        }),
        0x0001 => Ok(Encapsulation {
            big_endian: false,
            max_align: 8,
        }),
        0x0006 => Ok(Encapsulation {
            big_endian: true,
            max_align: 4,
        }),
        0x0007 => Ok(Encapsulation {
            big_endian: false,
            max_align: 4,
        }),
        0x0002 | 0x0003 | 0x000a | 0x000b => Err(err(format!(
            "encapsulation 0x{id:04x} is a parameter-list (PL_CDR) encoding, which geoswim does not decode"
        ))),
        0x0008 | 0x0009 => Err(err(format!(
            "encapsulation 0x{id:04x} is delimited XCDR2 (D_CDR2), which geoswim does not decode"
        ))),
        _ => Err(err(format!("unknown CDR encapsulation 0x{id:04x}"))),
    }
}

/// A cursor over one CDR message.
#[derive(Debug, Clone)]
struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    be: bool,
    max_align: usize,
}

macro_rules! read_num {
    ($name:ident, $t:ty, $n:expr) => {
        #[inline]
        fn $name(&mut self) -> Option<$t> {
            self.align($n);
            let b = self.take($n)?;
            let mut a = [0u8; $n];
            a.copy_from_slice(b);
            Some(if self.be {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            })
        }
    };
}

impl<'a> Reader<'a> {
    /// A reader positioned after the encapsulation header.
    fn new(message: &'a [u8]) -> Result<Self, CdrError> {
        let e = encapsulation(message)?;
        Ok(Reader {
            buf: message,
            pos: 4,
            be: e.big_endian,
            max_align: e.max_align,
        })
    }

    #[inline]
    fn align(&mut self, n: usize) {
        let a = n.min(self.max_align);
        if a > 1 {
            let rel = self.pos - 4;
            let pad = (a - rel % a) % a;
            self.pos = self.pos.saturating_add(pad);
        }
    }

    #[inline]
    fn remaining(&self) -> usize {
        self.buf.len().saturating_sub(self.pos)
    }

    #[inline]
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.buf.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    read_num!(u16, u16, 2);
    read_num!(u32, u32, 4);
    read_num!(u64, u64, 8);

    #[inline]
    fn u8(&mut self) -> Option<u8> {
        self.take(1).map(|b| b[0])
    }

    /// String bytes without the NUL terminator.
    #[inline]
    fn string(&mut self) -> Result<&'a [u8], &'static str> {
        let n = self
            .u32()
            .ok_or("string length past the end of the message")? as usize;
        let b = self
            .take(n)
            .ok_or("string runs past the end of the message")?;
        Ok(match b.split_last() {
            Some((0, s)) => s,
            _ => b,
        })
    }

    /// Read one primitive as a number: ints in `.0`, floats in `.1`.
    #[inline]
    fn prim(&mut self, p: Primitive) -> Option<Num> {
        Some(match p {
            Primitive::Bool | Primitive::Byte | Primitive::Char | Primitive::UInt8 => {
                Num::Int(self.u8()? as i64)
            }
            Primitive::Int8 => Num::Int(self.u8()? as i8 as i64),
            Primitive::Int16 => Num::Int(self.u16()? as i16 as i64),
            Primitive::UInt16 => Num::Int(self.u16()? as i64),
            Primitive::Int32 => Num::Int(self.u32()? as i32 as i64),
            Primitive::UInt32 => Num::Int(self.u32()? as i64),
            Primitive::Int64 => Num::Int(self.u64()? as i64),
            Primitive::UInt64 => Num::UInt(self.u64()?),
            Primitive::Float32 => Num::Float(f32::from_bits(self.u32()?) as f64),
            Primitive::Float64 => Num::Float(f64::from_bits(self.u64()?)),
            Primitive::String | Primitive::WString => return None,
        })
    }
}

#[derive(Debug, Clone, Copy)]
enum Num {
    Int(i64),
    UInt(u64),
    Float(f64),
}

/// A message type with every nested type resolved.
#[derive(Debug, Clone)]
pub struct CompiledType {
    /// `pkg/Type`.
    pub name: String,
    /// Fields in wire order.
    pub fields: Vec<CompiledField>,
    /// Smallest possible serialized size (at least 1), used to bound sequence counts.
    pub min_size: usize,
}

/// One field of a [`CompiledType`].
#[derive(Debug, Clone)]
pub struct CompiledField {
    /// Field name.
    pub name: String,
    /// Element type.
    pub kind: FieldKind,
    /// Array kind.
    pub array: ArrayKind,
}

/// The element type of a [`CompiledField`].
#[derive(Debug, Clone)]
pub enum FieldKind {
    /// A primitive.
    Primitive(Primitive),
    /// A nested message.
    Message(Arc<CompiledType>),
}

impl CompiledType {
    /// Compile the root type of `schema`, resolving every nested type.
    pub fn compile(schema: &MessageSchema) -> Result<Arc<CompiledType>, SchemaError> {
        schema.check()?;
        let mut memo = HashMap::new();
        compile_rec(schema, &schema.root, &mut memo, 0)
    }

    /// The field called `name`.
    pub fn field(&self, name: &str) -> Option<&CompiledField> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The field at a dotted path (`header.stamp.sec`; `markers[].translation` steps into
    /// array elements).
    pub fn field_at(&self, path: &str) -> Option<&CompiledField> {
        let mut ty = self;
        let mut parts = path.split('.').peekable();
        while let Some(p) = parts.next() {
            let f = ty.field(p.trim_end_matches("[]"))?;
            if parts.peek().is_none() {
                return Some(f);
            }
            match &f.kind {
                FieldKind::Message(m) => ty = m,
                FieldKind::Primitive(_) => return None,
            }
        }
        None
    }
}

fn compile_rec(
    schema: &MessageSchema,
    name: &str,
    memo: &mut HashMap<String, Arc<CompiledType>>,
    depth: usize,
) -> Result<Arc<CompiledType>, SchemaError> {
    if let Some(t) = memo.get(name) {
        return Ok(t.clone());
    }
    if depth > 64 {
        return Err(SchemaError {
            message: format!("type '{name}' nested too deep"),
        });
    }
    let def = schema.get(name)?;
    let mut fields = Vec::with_capacity(def.fields.len());
    let mut min = 0usize;
    for f in &def.fields {
        let kind = match &f.base {
            BaseType::Primitive(p) => FieldKind::Primitive(*p),
            BaseType::Message(m) => FieldKind::Message(compile_rec(schema, m, memo, depth + 1)?),
        };
        let elem_min = match &kind {
            FieldKind::Primitive(p) => p.size(),
            FieldKind::Message(m) => m.min_size,
        };
        min = min.saturating_add(match f.array {
            ArrayKind::Single => elem_min,
            ArrayKind::Fixed(n) => elem_min.saturating_mul(n),
            ArrayKind::Unbounded | ArrayKind::Bounded(_) => 4,
        });
        fields.push(CompiledField {
            name: f.name.clone(),
            kind,
            array: f.array,
        });
    }
    if fields.is_empty() {
        // rosidl gives an empty message one `uint8 structure_needs_at_least_one_member`
        // when it goes through IDL; that byte is on the wire.
        fields.push(CompiledField {
            name: "structure_needs_at_least_one_member".into(),
            kind: FieldKind::Primitive(Primitive::UInt8),
            array: ArrayKind::Single,
        });
        min = 1;
    }
    let t = Arc::new(CompiledType {
        name: name.to_string(),
        fields,
        min_size: min.max(1),
    });
    memo.insert(name.to_string(), t.clone());
    Ok(t)
}

/// A decoded value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `bool`.
    Bool(bool),
    /// Signed integers (and `uint8`…`uint32`, `byte`, `char`).
    Int(i64),
    /// `uint64`.
    UInt(u64),
    /// `float32` / `float64`.
    Float(f64),
    /// `string`.
    String(String),
    /// A sequence or array of `uint8`, `byte` or `char`.
    Bytes(Vec<u8>),
    /// Any other sequence or array.
    Array(Vec<Value>),
    /// A nested message: fields in order.
    Struct(Vec<(String, Value)>),
}

impl Value {
    /// The value at a dotted path (`header.stamp.sec`, `markers.3.translation.x`).
    pub fn get(&self, path: &str) -> Option<&Value> {
        let mut v = self;
        for p in path.split('.').filter(|p| !p.is_empty()) {
            v = match v {
                Value::Struct(fs) => fs.iter().find(|(n, _)| n == p).map(|(_, v)| v)?,
                Value::Array(a) => a.get(p.parse::<usize>().ok()?)?,
                _ => return None,
            };
        }
        Some(v)
    }

    /// As a float (any numeric value).
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::Float(x) => Some(x),
            Value::Int(i) => Some(i as f64),
            Value::UInt(u) => Some(u as f64),
            Value::Bool(b) => Some(b as i64 as f64),
            _ => None,
        }
    }

    /// As an integer (integer and bool values only).
    pub fn as_i64(&self) -> Option<i64> {
        match *self {
            Value::Int(i) => Some(i),
            Value::UInt(u) => i64::try_from(u).ok(),
            Value::Bool(b) => Some(b as i64),
            _ => None,
        }
    }

    /// As a string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// As a list of values.
    pub fn as_array(&self) -> Option<&[Value]> {
        match self {
            Value::Array(a) => Some(a),
            _ => None,
        }
    }
}

#[derive(Clone, Copy)]
enum Seg<'s> {
    Field(&'s str),
    Index(usize),
}

fn path_string(segs: &[Seg<'_>]) -> String {
    let mut s = String::new();
    for seg in segs {
        match seg {
            Seg::Field(f) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(f);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Decode a whole message into a [`Value::Struct`].
pub fn decode_value(ty: &CompiledType, message: &[u8]) -> Result<Value, CdrError> {
    let mut r = Reader::new(message)?;
    let mut path = Vec::new();
    decode_struct(ty, &mut r, &mut path)
}

fn decode_struct<'s>(
    ty: &'s CompiledType,
    r: &mut Reader<'_>,
    path: &mut Vec<Seg<'s>>,
) -> Result<Value, CdrError> {
    let mut out = Vec::with_capacity(ty.fields.len());
    for f in &ty.fields {
        path.push(Seg::Field(&f.name));
        let v = decode_field(f, r, path)?;
        path.pop();
        out.push((f.name.clone(), v));
    }
    Ok(Value::Struct(out))
}

fn oob(r: &Reader<'_>, path: &[Seg<'_>], what: &str) -> CdrError {
    CdrError {
        offset: r.pos.min(r.buf.len()),
        path: path_string(path),
        message: format!("{what} past the end of the message ({} bytes)", r.buf.len()),
    }
}

fn seq_count(
    r: &mut Reader<'_>,
    array: ArrayKind,
    elem_min: usize,
    path: &[Seg<'_>],
) -> Result<usize, CdrError> {
    let n = match array {
        ArrayKind::Fixed(n) => n,
        _ => {
            let at = r.pos;
            let n = r.u32().ok_or_else(|| oob(r, path, "sequence count"))? as usize;
            if let ArrayKind::Bounded(b) = array
                && n > b
            {
                return Err(CdrError {
                    offset: at,
                    path: path_string(path),
                    message: format!("sequence of {n} elements exceeds its bound {b}"),
                });
            }
            n
        }
    };
    if n.saturating_mul(elem_min.max(1)) > r.remaining() {
        return Err(CdrError {
            offset: r.pos,
            path: path_string(path),
            message: format!(
                "{n} elements of at least {elem_min} bytes do not fit in the {} bytes left",
                r.remaining()
            ),
        });
    }
    Ok(n)
}

fn decode_prim(p: Primitive, r: &mut Reader<'_>, path: &[Seg<'_>]) -> Result<Value, CdrError> {
    match p {
        Primitive::String => {
            let s = r.string().map_err(|m| oob(r, path, m))?;
            Ok(Value::String(String::from_utf8_lossy(s).into_owned()))
        }
        Primitive::WString => Err(CdrError {
            offset: r.pos,
            path: path_string(path),
            message: "wstring fields are not supported".into(),
        }),
        Primitive::Bool => Ok(Value::Bool(
            r.u8().ok_or_else(|| oob(r, path, "bool"))? != 0,
        )),
        _ => match r.prim(p).ok_or_else(|| oob(r, path, "value"))? {
            Num::Int(i) => Ok(Value::Int(i)),
            Num::UInt(u) => Ok(Value::UInt(u)),
            Num::Float(x) => Ok(Value::Float(x)),
        },
    }
}

fn decode_field<'s>(
    f: &'s CompiledField,
    r: &mut Reader<'_>,
    path: &mut Vec<Seg<'s>>,
) -> Result<Value, CdrError> {
    if f.array == ArrayKind::Single {
        return match &f.kind {
            FieldKind::Primitive(p) => decode_prim(*p, r, path),
            FieldKind::Message(m) => decode_struct(m, r, path),
        };
    }
    let elem_min = match &f.kind {
        FieldKind::Primitive(p) => p.size(),
        FieldKind::Message(m) => m.min_size,
    };
    let n = seq_count(r, f.array, elem_min, path)?;
    match &f.kind {
        FieldKind::Primitive(Primitive::UInt8 | Primitive::Byte | Primitive::Char) => {
            let b = r.take(n).ok_or_else(|| oob(r, path, "byte array"))?;
            Ok(Value::Bytes(b.to_vec()))
        }
        kind => {
            let mut out = Vec::with_capacity(n);
            for i in 0..n {
                path.push(Seg::Index(i));
                out.push(match kind {
                    FieldKind::Primitive(p) => decode_prim(*p, r, path)?,
                    FieldKind::Message(m) => decode_struct(m, r, path)?,
                });
                path.pop();
            }
            Ok(Value::Array(out))
        }
    }
}

fn skip_field(f: &CompiledField, r: &mut Reader<'_>) -> Result<(), &'static str> {
    let n = match f.array {
        ArrayKind::Single => 1,
        ArrayKind::Fixed(n) => n,
        _ => r.u32().ok_or("sequence count past the end")? as usize,
    };
    match &f.kind {
        FieldKind::Primitive(p) if !p.is_string() => {
            let s = p.size();
            if n > 0 {
                r.align(s);
            }
            let bytes = n.checked_mul(s).ok_or("absurd array size")?;
            r.take(bytes).ok_or("array runs past the end")?;
        }
        FieldKind::Primitive(Primitive::WString) => return Err("wstring fields are not supported"),
        FieldKind::Primitive(_) => {
            if n > r.remaining() / 4 + 1 {
                return Err("sequence count larger than the bytes left");
            }
            for _ in 0..n {
                r.string()?;
            }
        }
        FieldKind::Message(m) => {
            if n.saturating_mul(m.min_size) > r.remaining() {
                return Err("sequence count larger than the bytes left");
            }
            for _ in 0..n {
                for sf in &m.fields {
                    skip_field(sf, r)?;
                }
            }
        }
    }
    Ok(())
}

/// Receives the values a [`Plan`] extracts. Slots are the numbers given to [`Plan::compile`].
pub trait Sink<'a> {
    /// An integer (or bool) field.
    fn int(&mut self, slot: u16, value: i64);
    /// A float field.
    fn float(&mut self, slot: u16, value: f64);
    /// A string field (bytes, without the NUL).
    fn string(&mut self, slot: u16, value: &'a [u8]);
    /// A `uint8[]`/`byte[]`/`char[]` field.
    fn bytes(&mut self, slot: u16, value: &'a [u8]);
    /// A sequence of messages starts, with `count` elements.
    fn begin_seq(&mut self, slot: u16, count: usize);
    /// One element of the sequence `slot` is complete.
    fn end_element(&mut self, slot: u16);
}

#[derive(Debug, Clone)]
enum Op {
    Skip {
        field: CompiledField,
        path: Arc<str>,
    },
    Prim {
        prim: Primitive,
        slot: u16,
        path: Arc<str>,
    },
    Bytes {
        slot: u16,
        array: ArrayKind,
        path: Arc<str>,
    },
    Seq {
        slot: u16,
        array: ArrayKind,
        min_elem: usize,
        body: Vec<Op>,
        path: Arc<str>,
    },
}

/// A compiled extraction plan: the fields a reader wants, in wire order, everything else
/// skipped. Compile once per channel, run per message.
#[derive(Debug, Clone)]
pub struct Plan {
    ops: Vec<Op>,
    found: Vec<(String, u16)>,
}

impl Plan {
    /// Compile a plan for `ty` extracting the given `(path, slot)` pairs.
    ///
    /// Paths are dotted (`header.stamp.sec`); a sequence or fixed array of messages is
    /// named `markers[]` and its element fields `markers[].translation.x`. A sequence's own
    /// slot must be listed for its element fields to be extracted. A `uint8[]` field is
    /// extracted whole as bytes. Paths the type does not have are left out; see
    /// [`Plan::has`].
    pub fn compile(ty: &CompiledType, wants: &[(&str, u16)]) -> Plan {
        let mut found = Vec::new();
        let ops = compile_ops(ty, "", wants, &mut found);
        Plan { ops, found }
    }

    /// Whether the path was found in the type (with a usable type).
    pub fn has(&self, path: &str) -> bool {
        self.found.iter().any(|(p, _)| p == path)
    }

    /// Run the plan on one message.
    pub fn run<'a, S: Sink<'a>>(&self, message: &'a [u8], sink: &mut S) -> Result<(), CdrError> {
        let mut r = Reader::new(message)?;
        let mut idx = Vec::new();
        run_ops(&self.ops, &mut r, sink, &mut idx)
    }
}

fn compile_ops(
    ty: &CompiledType,
    prefix: &str,
    wants: &[(&str, u16)],
    found: &mut Vec<(String, u16)>,
) -> Vec<Op> {
    let mut ops = Vec::new();
    for f in &ty.fields {
        let p = format!("{prefix}{}", f.name);
        let want = |q: &str| wants.iter().find(|(w, _)| *w == q).map(|(_, s)| *s);
        let any_under = |q: &str| wants.iter().any(|(w, _)| w.starts_with(q));
        let skip = Op::Skip {
            field: f.clone(),
            path: Arc::from(p.as_str()),
        };
        let op = match (&f.kind, f.array) {
            (FieldKind::Primitive(prim), ArrayKind::Single) => match want(&p) {
                Some(slot) if *prim != Primitive::WString => {
                    found.push((p.clone(), slot));
                    Op::Prim {
                        prim: *prim,
                        slot,
                        path: Arc::from(p.as_str()),
                    }
                }
                _ => skip,
            },
            (FieldKind::Primitive(Primitive::UInt8 | Primitive::Byte | Primitive::Char), array) => {
                match want(&p) {
                    Some(slot) => {
                        found.push((p.clone(), slot));
                        Op::Bytes {
                            slot,
                            array,
                            path: Arc::from(p.as_str()),
                        }
                    }
                    None => skip,
                }
            }
            (FieldKind::Primitive(_), _) => skip,
            (FieldKind::Message(m), ArrayKind::Single) => {
                if any_under(&format!("{p}.")) {
                    let inner = compile_ops(m, &format!("{p}."), wants, found);
                    ops.extend(inner);
                    continue;
                }
                skip
            }
            (FieldKind::Message(m), array) => {
                let sp = format!("{p}[]");
                match want(&sp) {
                    Some(slot) => {
                        found.push((sp.clone(), slot));
                        Op::Seq {
                            slot,
                            array,
                            min_elem: m.min_size,
                            body: compile_ops(m, &format!("{sp}."), wants, found),
                            path: Arc::from(sp.as_str()),
                        }
                    }
                    None => skip,
                }
            }
        };
        ops.push(op);
    }
    ops
}

fn indexed_path(template: &str, idx: &[usize]) -> String {
    let mut out = String::with_capacity(template.len() + 8);
    let mut it = idx.iter();
    let mut rest = template;
    while let Some(pos) = rest.find("[]") {
        out.push_str(&rest[..pos]);
        match it.next() {
            Some(i) => out.push_str(&format!("[{i}]")),
            None => out.push_str("[]"),
        }
        rest = &rest[pos + 2..];
    }
    out.push_str(rest);
    out
}

fn plan_err(r: &Reader<'_>, at: usize, path: &str, idx: &[usize], message: String) -> CdrError {
    let _ = r;
    CdrError {
        offset: at,
        path: indexed_path(path, idx),
        message,
    }
}

fn run_ops<'a, S: Sink<'a>>(
    ops: &[Op],
    r: &mut Reader<'a>,
    sink: &mut S,
    idx: &mut Vec<usize>,
) -> Result<(), CdrError> {
    for op in ops {
        match op {
            Op::Prim { prim, slot, path } => {
                let at = r.pos;
                if *prim == Primitive::String {
                    match r.string() {
                        Ok(s) => sink.string(*slot, s),
                        Err(m) => {
                            return Err(plan_err(r, at.min(r.buf.len()), path, idx, m.into()));
                        }
                    }
                } else {
                    match r.prim(*prim) {
                        Some(Num::Int(i)) => sink.int(*slot, i),
                        Some(Num::UInt(u)) => sink.int(*slot, u as i64),
                        Some(Num::Float(x)) => sink.float(*slot, x),
                        None => {
                            return Err(plan_err(
                                r,
                                at.min(r.buf.len()),
                                path,
                                idx,
                                format!(
                                    "value past the end of the message ({} bytes)",
                                    r.buf.len()
                                ),
                            ));
                        }
                    }
                }
            }
            Op::Bytes { slot, array, path } => {
                let at = r.pos;
                let n = match array {
                    ArrayKind::Fixed(n) => Some(*n),
                    ArrayKind::Single => Some(1),
                    _ => r.u32().map(|n| n as usize),
                };
                match n.and_then(|n| r.take(n)) {
                    Some(b) => sink.bytes(*slot, b),
                    None => {
                        return Err(plan_err(
                            r,
                            at.min(r.buf.len()),
                            path,
                            idx,
                            format!(
                                "byte array past the end of the message ({} bytes)",
                                r.buf.len()
                            ),
                        ));
                    }
                }
            }
            Op::Skip { field, path } => {
                let at = r.pos;
                if let Err(m) = skip_field(field, r) {
                    return Err(plan_err(r, at.min(r.buf.len()), path, idx, m.into()));
                }
            }
            Op::Seq {
                slot,
                array,
                min_elem,
                body,
                path,
            } => {
                let at = r.pos;
                let n = match array {
                    ArrayKind::Fixed(n) => *n,
                    _ => match r.u32() {
                        Some(n) => n as usize,
                        None => {
                            return Err(plan_err(
                                r,
                                at.min(r.buf.len()),
                                path,
                                idx,
                                "sequence count past the end of the message".into(),
                            ));
                        }
                    },
                };
                if n.saturating_mul(*min_elem) > r.remaining() {
                    return Err(plan_err(
                        r,
                        at,
                        path,
                        idx,
                        format!(
                            "{n} elements of at least {min_elem} bytes do not fit in the {} bytes left",
                            r.remaining()
                        ),
                    ));
                }
                sink.begin_seq(*slot, n);
                idx.push(0);
                for i in 0..n {
                    if let Some(last) = idx.last_mut() {
                        *last = i;
                    }
                    run_ops(body, r, sink, idx)?;
                    sink.end_element(*slot);
                }
                idx.pop();
            }
        }
    }
    Ok(())
}

/// A CDR_LE message writer (encapsulation `00 01 00 00`, XCDR1 alignment).
#[derive(Debug, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Self::new()
    }
}

impl Writer {
    /// A new message holding only the encapsulation header.
    pub fn new() -> Self {
        Writer {
            buf: vec![0, 1, 0, 0],
        }
    }

    fn align(&mut self, n: usize) {
        let rel = self.buf.len() - 4;
        let pad = (n - rel % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// Write a `uint8` / `int8` (as its byte) / `bool`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// Write a `uint16`.
    pub fn u16(&mut self, v: u16) {
        self.align(2);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Write a `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Write an `int32`.
    pub fn i32(&mut self, v: i32) {
        self.u32(v as u32);
    }
    /// Write a `float32`.
    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    /// Write a `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    /// Write a `string` (length including the NUL, bytes, NUL).
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// The finished message.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2msg::parse_schema;

    const MARKERS: &str = "std_msgs/Header header\nuint32 frame_number\nMarker[] markers\n\
================================================================================\n\
MSG: mocap4r2_msgs/Marker\nint8 id_type\nint32 marker_index\nstring marker_name\ngeometry_msgs/Point translation\n\
================================================================================\n\
MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
================================================================================\n\
MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";

    fn worked_example() -> Vec<u8> {
        // research note §A.7.4: frame_id "mocap", one marker "a:1".
        let mut w = Writer::new();
        w.i32(7);
        w.u32(9);
        w.string("mocap");
        w.u32(42);
        w.u32(1);
        w.u8(2);
        w.i32(5);
        w.string("a:1");
        w.f64(1.5);
        w.f64(-2.0);
        w.f64(0.25);
        w.finish()
    }

    #[test]
    fn worked_layout_and_value_tree() {
        let m = worked_example();
        assert_eq!(m.len(), 76, "72 bytes of payload + 4 header");
        let ty = CompiledType::compile(
            &parse_schema("mocap4r2_msgs/msg/Markers", MARKERS).expect("schema"),
        )
        .expect("compiles");
        let v = decode_value(&ty, &m).expect("decodes");
        assert_eq!(
            v.get("header.frame_id").and_then(Value::as_str),
            Some("mocap")
        );
        assert_eq!(
            v.get("header.stamp.nanosec").and_then(Value::as_i64),
            Some(9)
        );
        assert_eq!(v.get("frame_number").and_then(Value::as_i64), Some(42));
        assert_eq!(
            v.get("markers.0.marker_name").and_then(Value::as_str),
            Some("a:1")
        );
        assert_eq!(
            v.get("markers.0.translation.y").and_then(Value::as_f64),
            Some(-2.0)
        );
        // Truncations are errors naming a path and an offset, never panics.
        for cut in 0..m.len() {
            let e = decode_value(&ty, &m[..cut]).expect_err("truncated");
            assert!(e.offset <= cut, "{e}");
        }
        let e = decode_value(&ty, &m[..66]).expect_err("cut");
        assert_eq!(e.path, "markers[0].translation.y");
        assert!(e.to_string().contains("at byte 60"), "{e}");
        // Absurd counts are refused before allocating.
        let mut bad = m.clone();
        bad[28..32].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = decode_value(&ty, &bad).expect_err("absurd");
        assert!(e.message.contains("do not fit"), "{e}");
        // Encapsulations.
        let mut pl = m.clone();
        pl[1] = 3;
        assert!(
            decode_value(&ty, &pl)
                .expect_err("pl")
                .message
                .contains("parameter-list")
        );
        pl[1] = 0x42;
        assert!(
            decode_value(&ty, &pl)
                .expect_err("unknown")
                .message
                .contains("unknown")
        );
    }

    #[test]
    fn big_endian_and_xcdr2() {
        let schema = parse_schema("p/T", "uint8 a\nfloat64 b\nint16[2] c\n").expect("schema");
        let ty = CompiledType::compile(&schema).expect("compiles");
        // CDR_BE: a at 0, pad to 8, b, c at 16.
        let mut be = vec![0, 0, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0];
        be.extend_from_slice(&2.5f64.to_be_bytes());
        be.extend_from_slice(&(-3i16).to_be_bytes());
        be.extend_from_slice(&4i16.to_be_bytes());
        let v = decode_value(&ty, &be).expect("be");
        assert_eq!(v.get("b").and_then(Value::as_f64), Some(2.5));
        assert_eq!(v.get("c.0").and_then(Value::as_i64), Some(-3));
        // XCDR2 LE: 8-byte values aligned to 4 only.
        let mut x2 = vec![0, 7, 0, 0, 7, 0, 0, 0];
        x2.extend_from_slice(&2.5f64.to_le_bytes());
        x2.extend_from_slice(&(-3i16).to_le_bytes());
        x2.extend_from_slice(&4i16.to_le_bytes());
        let v = decode_value(&ty, &x2).expect("xcdr2");
        assert_eq!(v.get("b").and_then(Value::as_f64), Some(2.5));
        assert_eq!(v.get("c.1").and_then(Value::as_i64), Some(4));
    }

    struct Collect(Vec<String>);
    impl<'a> Sink<'a> for Collect {
        fn int(&mut self, slot: u16, value: i64) {
            self.0.push(format!("{slot}:i{value}"));
        }
        fn float(&mut self, slot: u16, value: f64) {
            self.0.push(format!("{slot}:f{value}"));
        }
        fn string(&mut self, slot: u16, value: &'a [u8]) {
            self.0
                .push(format!("{slot}:s{}", String::from_utf8_lossy(value)));
        }
        fn bytes(&mut self, slot: u16, value: &'a [u8]) {
            self.0.push(format!("{slot}:b{}", value.len()));
        }
        fn begin_seq(&mut self, slot: u16, count: usize) {
            self.0.push(format!("{slot}:n{count}"));
        }
        fn end_element(&mut self, slot: u16) {
            self.0.push(format!("{slot}:end"));
        }
    }

    #[test]
    fn plan_extracts_and_names_paths() {
        let ty = CompiledType::compile(
            &parse_schema("mocap4r2_msgs/msg/Markers", MARKERS).expect("schema"),
        )
        .expect("compiles");
        let plan = Plan::compile(
            &ty,
            &[
                ("header.stamp.sec", 0),
                ("markers[]", 1),
                ("markers[].marker_name", 2),
                ("markers[].translation.z", 3),
                ("markers[].nope", 4),
            ],
        );
        assert!(plan.has("markers[].translation.z"));
        assert!(!plan.has("markers[].nope"));
        let m = worked_example();
        let mut c = Collect(Vec::new());
        plan.run(&m, &mut c).expect("runs");
        assert_eq!(c.0, ["0:i7", "1:n1", "2:sa:1", "3:f0.25", "1:end"]);
        let e = plan
            .run(&m[..70], &mut Collect(Vec::new()))
            .expect_err("cut");
        assert_eq!(e.path, "markers[0].translation.z");
        assert_eq!(e.offset, 68);
    }
}
