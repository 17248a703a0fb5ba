//! A parser for `ros2msg` schema text, as embedded in ROS 2 MCAP files.
//!
//! The schema data of a channel is the top-level `.msg` text followed by one
//! block per dependency, each introduced by a line of `=` and a line
//! `MSG: pkg/Type` (newer rosbag2 also writes `SRV:` and `ACTION:` blocks).
//! [`parse_schema`] turns it into a [`MessageSchema`]: every block's fields,
//! with type names resolved to `pkg/Type` (`pkg/msg/Type` ≡ `pkg/Type`,
//! same-package short names are prefixed with the enclosing package, and
//! `Header` means `std_msgs/Header`). `builtin_interfaces/Time` and
//! `Duration` are known even when no block defines them.
//!
//! Blocks are parsed independently: a block that does not parse (a `.srv`
//! body with `---`, an unknown syntax) is remembered as an error and only
//! reported if a type that is actually needed refers to it.

use std::collections::HashMap;
use std::fmt;

/// A primitive ROS 2 field type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    /// `bool` (1 byte).
    Bool,
    /// `byte` (1 byte, unsigned).
    Byte,
    /// `char` (1 byte).
    Char,
    /// `int8`.
    Int8,
    /// `uint8`.
    UInt8,
    /// `int16`.
    Int16,
    /// `uint16`.
    UInt16,
    /// `int32`.
    Int32,
    /// `uint32`.
    UInt32,
    /// `int64`.
    Int64,
    /// `uint64`.
    UInt64,
    /// `float32`.
    Float32,
    /// `float64`.
    Float64,
    /// `string` (optionally bounded, `string<=N`).
    String,
    /// `wstring` (parsed, but not decoded).
    WString,
}

impl Primitive {
    /// The primitive named `name` (`float64`, `string`, …), if it is one.
    pub fn from_name(name: &str) -> Option<Primitive> {
        Some(match name {
            "bool" => Primitive::Bool,
            "byte" => Primitive::Byte,
            "char" => Primitive::Char,
            "int8" => Primitive::Int8,
            "uint8" => Primitive::UInt8,
            "int16" => Primitive::Int16,
            "uint16" => Primitive::UInt16,
            "int32" => Primitive::Int32,
            "uint32" => Primitive::UInt32,
            "int64" => Primitive::Int64,
            "uint64" => Primitive::UInt64,
            "float32" => Primitive::Float32,
            "float64" => Primitive::Float64,
            "string" => Primitive::String,
            "wstring" => Primitive::WString,
            _ => return None,
        })
    }

    /// Size in bytes on the wire for fixed-size primitives; the length prefix (4) for strings.
    pub fn size(self) -> usize {
        match self {
            Primitive::Bool
            | Primitive::Byte
            | Primitive::Char
            | Primitive::Int8
            | Primitive::UInt8 => 1,
            Primitive::Int16 | Primitive::UInt16 => 2,
            Primitive::Int32
            | Primitive::UInt32
            | Primitive::Float32
            | Primitive::String
            | Primitive::WString => 4,
            Primitive::Int64 | Primitive::UInt64 | Primitive::Float64 => 8,
        }
    }

    /// Whether this is a (w)string.
    pub fn is_string(self) -> bool {
        matches!(self, Primitive::String | Primitive::WString)
    }
}

/// The base type of a field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BaseType {
    /// A primitive.
    Primitive(Primitive),
    /// A nested message, resolved to `pkg/Type`.
    Message(String),
}

/// Whether a field is a single value or an array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    /// A single value.
    Single,
    /// `T[N]`: exactly N elements, no count on the wire.
    Fixed(usize),
    /// `T[]`: a u32 count then the elements.
    Unbounded,
    /// `T[<=N]`: like `T[]`, at most N elements.
    Bounded(usize),
}

/// One serialized field of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Field name.
    pub name: String,
    /// Base type.
    pub base: BaseType,
    /// Array kind.
    pub array: ArrayKind,
    /// `string<=N`: the bound.
    pub string_bound: Option<usize>,
    /// The default value text, if the definition gives one (does not change the wire format).
    pub default: Option<String>,
}

/// A constant (`TYPE NAME=VALUE`; not serialized).
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    /// Type name as written.
    pub type_name: String,
    /// Constant name.
    pub name: String,
    /// Value text.
    pub value: String,
}

/// One message definition.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MessageDef {
    /// Full name, `pkg/Type`.
    pub name: String,
    /// Serialized fields, in wire order.
    pub fields: Vec<Field>,
    /// Constants.
    pub constants: Vec<Constant>,
}

impl MessageDef {
    /// The field called `name`.
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }
}

/// An error of the schema parser or resolver, naming the block and line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaError {
    /// What is wrong (with block name and line).
    pub message: String,
}

impl fmt::Display for SchemaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SchemaError {}

fn serr(message: impl Into<String>) -> SchemaError {
    SchemaError {
        message: message.into(),
    }
}

/// A parsed schema: the root message and every dependency block.
#[derive(Debug, Clone, Default)]
pub struct MessageSchema {
    /// Root type, `pkg/Type`.
    pub root: String,
    defs: HashMap<String, Result<MessageDef, SchemaError>>,
}

/// Normalise a type name: `pkg/msg/Type` → `pkg/Type`, `Header` → `std_msgs/Header`, a
/// short name → `<package>/Name`.
pub fn normalize_type_name(name: &str, package: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [only] if *only == "Header" => "std_msgs/Header".to_string(),
        [only] => {
            if package.is_empty() {
                (*only).to_string()
            } else {
                format!("{package}/{only}")
            }
        }
        [pkg, ty] => format!("{pkg}/{ty}"),
        [pkg, _kind, ty] => format!("{pkg}/{ty}"),
        _ => name.to_string(),
    }
}

fn package_of(full: &str) -> &str {
    full.split('/').next().unwrap_or("")
}

impl MessageSchema {
    /// The root message definition.
    pub fn root_def(&self) -> Result<&MessageDef, SchemaError> {
        self.get(&self.root)
    }

    /// The definition of `pkg/Type` (or an error saying why it is unavailable).
    pub fn get(&self, name: &str) -> Result<&MessageDef, SchemaError> {
        match self.defs.get(name) {
            Some(Ok(d)) => Ok(d),
            Some(Err(e)) => Err(e.clone()),
            None => match builtin(name) {
                Some(d) => Ok(d),
                None => Err(serr(format!(
                    "type '{name}' is used but the schema text has no 'MSG: {name}' block"
                ))),
            },
        }
    }

    /// Check that every type reachable from the root is defined and parses, with no
    /// recursion.
    pub fn check(&self) -> Result<(), SchemaError> {
        let mut stack = Vec::new();
        let mut done = HashMap::new();
        self.check_rec(&self.root, &mut stack, &mut done)
            .map(|_| ())
    }

    /// Checks `name` and returns its nesting height (0: no message fields). `done` holds
    /// the height of every type already checked, so a type used by many fields is walked
    /// once (without it, a chain of types each using the next twice is 2^depth work).
    fn check_rec(
        &self,
        name: &str,
        stack: &mut Vec<String>,
        done: &mut HashMap<String, usize>,
    ) -> Result<usize, SchemaError> {
        if stack.iter().any(|s| s == name) {
            return Err(serr(format!("type '{name}' contains itself")));
        }
        if let Some(&h) = done.get(name) {
            if stack.len() + h > 64 {
                return Err(serr("types are nested more than 64 deep"));
            }
            return Ok(h);
        }
        if stack.len() > 64 {
            return Err(serr("types are nested more than 64 deep"));
        }
        let def = self.get(name)?;
        stack.push(name.to_string());
        let mut height = 0;
        for f in &def.fields {
            if let BaseType::Message(m) = &f.base {
                let h = self
                    .check_rec(m, stack, done)
                    .map_err(|e| serr(format!("{name}.{}: {}", f.name, e.message)))?;
                height = height.max(h + 1);
            }
        }
        stack.pop();
        done.insert(name.to_string(), height);
        Ok(height)
    }
}

fn builtin(name: &str) -> Option<&'static MessageDef> {
    use std::sync::OnceLock;
    static TIME: OnceLock<MessageDef> = OnceLock::new();
    static DURATION: OnceLock<MessageDef> = OnceLock::new();
    let make = |n: &str| MessageDef {
        name: n.to_string(),
        fields: vec![
            Field {
                name: "sec".into(),
                base: BaseType::Primitive(Primitive::Int32),
                array: ArrayKind::Single,
                string_bound: None,
                default: None,
            },
            Field {
                name: "nanosec".into(),
                base: BaseType::Primitive(Primitive::UInt32),
                array: ArrayKind::Single,
                string_bound: None,
                default: None,
            },
        ],
        constants: Vec::new(),
    };
    match name {
        "builtin_interfaces/Time" => Some(TIME.get_or_init(|| make(name))),
        "builtin_interfaces/Duration" => Some(DURATION.get_or_init(|| make(name))),
        _ => None,
    }
}

fn is_separator(line: &str) -> bool {
    let t = line.trim();
    t.len() >= 3 && t.bytes().all(|b| b == b'=')
}

/// Parse the schema data of a channel whose schema is called `schema_name`
/// (`pkg/msg/Type` or `pkg/Type`). Zero-length text is an empty message.
///
/// Fails only if the schema name is malformed; errors inside blocks are kept and reported
/// when the type is used (see [`MessageSchema::get`], [`MessageSchema::check`]).
pub fn parse_schema(schema_name: &str, text: &str) -> Result<MessageSchema, SchemaError> {
    let root = normalize_type_name(schema_name.trim(), "");
    if !root.contains('/') {
        return Err(serr(format!(
            "schema name '{schema_name}' is not of the form pkg/msg/Type"
        )));
    }
    let mut schema = MessageSchema {
        root: root.clone(),
        defs: HashMap::new(),
    };
    // Split into blocks.
    let mut blocks: Vec<(String, String, usize, Vec<&str>)> = Vec::new(); // (kind, name, first line, lines)
    let mut cur: (String, String, usize, Vec<&str>) = ("MSG".into(), root.clone(), 1, Vec::new());
    let mut expect_header = false;
    for (i, line) in text.lines().enumerate() {
        let lineno = i + 1;
        if is_separator(line) {
            blocks.push(std::mem::replace(
                &mut cur,
                (String::new(), String::new(), lineno + 1, Vec::new()),
            ));
            expect_header = true;
            continue;
        }
        if expect_header {
            let t = line.trim();
            if t.is_empty() {
                continue;
            }
            expect_header = false;
            if let Some((kind, name)) = t.split_once(':') {
                let kind = kind.trim();
                if matches!(kind, "MSG" | "SRV" | "ACTION") {
                    cur.0 = kind.to_string();
                    cur.1 = name.trim().to_string();
                    cur.2 = lineno + 1;
                    continue;
                }
            }
            // A block without a header: remember it as unnamed (ignored).
            cur.0 = "UNNAMED".into();
            cur.3.push(line);
            continue;
        }
        cur.3.push(line);
    }
    blocks.push(cur);

    for (kind, name, first, lines) in blocks {
        match kind.as_str() {
            "MSG" => {
                let full = normalize_type_name(&name, "");
                let def = parse_block(&full, first, &lines);
                // The first definition of a type wins.
                schema.defs.entry(full).or_insert(def);
            }
            "SRV" | "ACTION" => {
                let full = normalize_type_name(&name, "");
                let parts: &[&str] = if kind == "SRV" {
                    &["_Request", "_Response"]
                } else {
                    &["_Goal", "_Result", "_Feedback"]
                };
                let mut sections: Vec<(usize, Vec<&str>)> = vec![(first, Vec::new())];
                for (k, l) in lines.iter().enumerate() {
                    if l.trim() == "---" {
                        sections.push((first + k + 1, Vec::new()));
                    } else if let Some(s) = sections.last_mut() {
                        s.1.push(l);
                    }
                }
                for (k, suffix) in parts.iter().enumerate() {
                    let n = format!("{full}{suffix}");
                    let def = match sections.get(k) {
                        Some((f, ls)) => parse_block(&n, *f, ls),
                        None => Err(serr(format!(
                            "{kind} block '{name}' has no section {} ({suffix})",
                            k + 1
                        ))),
                    };
                    schema.defs.entry(n).or_insert(def);
                }
            }
            _ => {}
        }
    }
    Ok(schema)
}

fn strip_comment(line: &str) -> &str {
    let mut in_quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match (in_quote, c) {
            (None, '#') => return &line[..i],
            (None, '"') | (None, '\'') => in_quote = Some(c),
            (Some(q), c) if c == q => in_quote = None,
            _ => {}
        }
    }
    line
}

fn is_ident(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn parse_block(full: &str, first_line: usize, lines: &[&str]) -> Result<MessageDef, SchemaError> {
    let package = package_of(full).to_string();
    let mut def = MessageDef {
        name: full.to_string(),
        ..Default::default()
    };
    for (k, raw) in lines.iter().enumerate() {
        let lineno = first_line + k;
        let at = |m: String| serr(format!("{full}, line {lineno} ('{}'): {m}", raw.trim()));
        if raw.trim() == "---" {
            return Err(at("a '---' separator inside a message definition".into()));
        }
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        // Type token.
        let (ty, rest) = match line.find(char::is_whitespace) {
            Some(i) => (&line[..i], line[i..].trim_start()),
            None => return Err(at("a type with no field name".into())),
        };
        // Constant? NAME=VALUE (spaces allowed around '=').
        let name_end = rest
            .find(|c: char| c.is_whitespace() || c == '=')
            .unwrap_or(rest.len());
        let name = &rest[..name_end];
        let after = rest[name_end..].trim_start();
        if !is_ident(name) {
            return Err(at(format!("'{name}' is not a valid field name")));
        }
        if let Some(value) = after.strip_prefix('=') {
            // For string constants the whole rest of the raw line is the value.
            let value = if ty.starts_with("string") {
                raw.split_once('=').map(|(_, v)| v.trim()).unwrap_or("")
            } else {
                value.trim()
            };
            def.constants.push(Constant {
                type_name: ty.to_string(),
                name: name.to_string(),
                value: value.to_string(),
            });
            continue;
        }
        let (base_text, array) = parse_array_suffix(ty).map_err(at)?;
        let (base_text, string_bound) = match base_text.split_once("<=") {
            Some((b, n)) => {
                let n = n
                    .parse::<usize>()
                    .map_err(|_| at(format!("bad string bound '{n}'")))?;
                (b, Some(n))
            }
            None => (base_text, None),
        };
        let base = match Primitive::from_name(base_text) {
            Some(p) => {
                if string_bound.is_some() && !p.is_string() {
                    return Err(at(format!("'{base_text}' cannot have a '<=' bound")));
                }
                BaseType::Primitive(p)
            }
            None => {
                if string_bound.is_some() {
                    return Err(at(format!("'{base_text}' cannot have a '<=' bound")));
                }
                if !base_text.split('/').all(|p| {
                    is_ident(p)
                        || p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') && !p.is_empty()
                }) {
                    return Err(at(format!("'{base_text}' is not a type name")));
                }
                BaseType::Message(normalize_type_name(base_text, &package))
            }
        };
        def.fields.push(Field {
            name: name.to_string(),
            base,
            array,
            string_bound,
            default: if after.is_empty() {
                None
            } else {
                Some(after.to_string())
            },
        });
    }
    Ok(def)
}

fn parse_array_suffix(ty: &str) -> Result<(&str, ArrayKind), String> {
    let Some(open) = ty.find('[') else {
        return Ok((ty, ArrayKind::Single));
    };
    let Some(inner) = ty[open + 1..].strip_suffix(']') else {
        return Err(format!("'{ty}': unclosed '['"));
    };
    let base = &ty[..open];
    let kind = if inner.is_empty() {
        ArrayKind::Unbounded
    } else if let Some(n) = inner.strip_prefix("<=") {
        ArrayKind::Bounded(
            n.parse()
                .map_err(|_| format!("'{ty}': bad array bound '{n}'"))?,
        )
    } else {
        // IDL arrays need a positive size; a zero-size one would also make a zero-width
        // message, which defeats the decoder's bytes-left bounds on work.
        match inner.parse() {
            Ok(0) => return Err(format!("'{ty}': a fixed array needs a positive size")),
            Ok(n) => ArrayKind::Fixed(n),
            Err(_) => return Err(format!("'{ty}': bad array size '{inner}'")),
        }
    };
    Ok((base, kind))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MARKERS: &str = "std_msgs/Header header\nuint32 frame_number\nMarker[] markers\n\
================================================================================\n\
MSG: mocap4r2_msgs/Marker\nint8 USE_NAME=0\nint8 USE_INDEX = 1 # comment\nint8 id_type\nint32 marker_index\n\
string marker_name\ngeometry_msgs/Point translation\n\
================================================================================\n\
MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
================================================================================\n\
MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y 0.0\nfloat64 z\n";

    #[test]
    fn parses_markers_with_short_names_and_constants() {
        let s = parse_schema("mocap4r2_msgs/msg/Markers", MARKERS).expect("parses");
        s.check().expect("complete");
        let root = s.root_def().expect("root");
        assert_eq!(root.name, "mocap4r2_msgs/Markers");
        assert_eq!(
            root.fields[2].base,
            BaseType::Message("mocap4r2_msgs/Marker".into())
        );
        assert_eq!(root.fields[2].array, ArrayKind::Unbounded);
        let m = s.get("mocap4r2_msgs/Marker").expect("marker");
        assert_eq!(m.constants.len(), 2);
        assert_eq!(m.constants[1].value, "1");
        assert_eq!(m.fields.len(), 4);
        let p = s.get("geometry_msgs/Point").expect("point");
        assert_eq!(p.fields[1].default.as_deref(), Some("0.0"));
        // Time is implicit.
        assert!(s.get("builtin_interfaces/Time").is_ok());
    }

    #[test]
    fn arrays_bounds_and_errors() {
        let s = parse_schema(
            "p/T",
            "string<=5 a\nint32[3] b\nfloat64[<=4] c\nstring<=3[<=2] d\nwstring w\nHeader h\n",
        )
        .expect("parses");
        let d = s.get("p/T").expect("def");
        assert_eq!(d.fields[0].string_bound, Some(5));
        assert_eq!(d.fields[1].array, ArrayKind::Fixed(3));
        assert_eq!(d.fields[2].array, ArrayKind::Bounded(4));
        assert_eq!(d.fields[3].array, ArrayKind::Bounded(2));
        assert_eq!(d.fields[3].string_bound, Some(3));
        assert_eq!(
            d.fields[5].base,
            BaseType::Message("std_msgs/Header".into())
        );
        let e = s.check().expect_err("no Header block");
        assert!(e.message.contains("std_msgs/Header"), "{e}");
        let s = parse_schema("p/T", "int32[x] b\n").expect("parses");
        assert!(s.root_def().expect_err("bad").message.contains("line 1"));
        assert!(parse_schema("nopkg", "").is_err());
    }

    #[test]
    fn srv_blocks_and_empty() {
        let text = "service_msgs/ServiceEventInfo info\nBasicTypes_Request[<=1] request\n\
================================================================================\n\
SRV: test_msgs/srv/BasicTypes\nbool a\n---\nbool b\nint8 c\n\
================================================================================\n\
MSG: service_msgs/ServiceEventInfo\nint8 event_type\n";
        let s = parse_schema("test_msgs/srv/BasicTypes_Event", text).expect("parses");
        s.check().expect("resolves");
        assert_eq!(
            s.get("test_msgs/BasicTypes_Response")
                .expect("resp")
                .fields
                .len(),
            2
        );
        let s = parse_schema("test_msgs/msg/Empty", "").expect("empty");
        assert!(s.root_def().expect("def").fields.is_empty());
    }
}
