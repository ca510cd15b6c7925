//! The parameter section: groups and parameters of the four data types, with multi-dimensional arrays stored in
//! FORTRAN order (first dimension varies fastest).

use super::bytes::{Bytes, err};
use crate::Result;

/// The data of one parameter, as stored (no scaling, no reinterpretation).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// Type −1: ASCII (or UTF-8) characters; the first dimension is the string length.
    Char(Vec<u8>),
    /// Type 1: bytes.
    Byte(Vec<u8>),
    /// Type 2: 16-bit signed integers (some parameters, such as `POINT:FRAMES` or `ANALOG:OFFSET` with an
    /// unsigned `ANALOG:FORMAT`, are meant to be read as unsigned; the typed accessors say where they do).
    Int(Vec<i16>),
    /// Type 4: 32-bit floats (already converted from VAX when the file is DEC).
    Float(Vec<f32>),
}

/// One parameter, `GROUP:NAME`.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The group's name (upper case as stored).
    pub group: String,
    /// The parameter's name.
    pub name: String,
    /// The description string.
    pub description: String,
    /// Whether the name length was stored negative (the parameter is locked against casual edits).
    pub locked: bool,
    /// The dimensions (at most 7); empty for a scalar.
    pub dims: Vec<usize>,
    /// The values, `dims` in FORTRAN order.
    pub value: ParamValue,
}

impl Parameter {
    /// The numeric values as `f64` (integers signed, bytes unsigned); empty for character data.
    pub fn reals(&self) -> Vec<f64> {
        match &self.value {
            ParamValue::Char(_) => Vec::new(),
            ParamValue::Byte(v) => v.iter().map(|&x| x as f64).collect(),
            ParamValue::Int(v) => v.iter().map(|&x| x as f64).collect(),
            ParamValue::Float(v) => v.iter().map(|&x| x as f64).collect(),
        }
    }

    /// The numeric values as integers (floats rounded to the nearest integer); empty for character data.
    pub fn ints(&self) -> Vec<i64> {
        match &self.value {
            ParamValue::Char(_) => Vec::new(),
            ParamValue::Byte(v) => v.iter().map(|&x| x as i64).collect(),
            ParamValue::Int(v) => v.iter().map(|&x| x as i64).collect(),
            ParamValue::Float(v) => v.iter().map(|&x| if x.is_finite() { x.round() as i64 } else { 0 }).collect(),
        }
    }

    /// Integer values read as unsigned 16-bit words (the convention for counts above 32767).
    pub fn uints(&self) -> Vec<u64> {
        match &self.value {
            ParamValue::Int(v) => v.iter().map(|&x| x as u16 as u64).collect(),
            _ => self.ints().into_iter().map(|x| x.max(0) as u64).collect(),
        }
    }

    /// Character data as strings: a parameter of dimensions `(len, n, …)` holds `n × …` strings of `len`
    /// characters; trailing spaces and NULs are trimmed. A 0- or 1-dimensional parameter is one string.
    /// Numeric parameters give an empty list.
    pub fn strings(&self) -> Vec<String> {
        let ParamValue::Char(bytes) = &self.value else { return Vec::new() };
        let len = self.dims.first().copied().unwrap_or(bytes.len()).max(1);
        if self.dims.len() <= 1 {
            return vec![trim(bytes)];
        }
        bytes.chunks(len).map(trim).collect()
    }

    /// The number of stored elements (characters for character data).
    pub fn len(&self) -> usize {
        match &self.value {
            ParamValue::Char(v) | ParamValue::Byte(v) => v.len(),
            ParamValue::Int(v) => v.len(),
            ParamValue::Float(v) => v.len(),
        }
    }

    /// Whether the parameter holds no value at all (some dimension is 0).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The stored type code: −1, 1, 2 or 4.
    pub fn type_code(&self) -> i8 {
        match self.value {
            ParamValue::Char(_) => -1,
            ParamValue::Byte(_) => 1,
            ParamValue::Int(_) => 2,
            ParamValue::Float(_) => 4,
        }
    }
}

fn trim(b: &[u8]) -> String {
    String::from_utf8_lossy(b).trim_end_matches([' ', '\0']).to_string()
}

/// A group of parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// The group's ID as stored (negative, −1 … −127).
    pub id: i8,
    /// The group's name.
    pub name: String,
    /// The description string.
    pub description: String,
    /// Whether the name length was stored negative.
    pub locked: bool,
}

/// The whole parameter section.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parameters {
    /// Groups in file order.
    pub groups: Vec<Group>,
    /// Parameters in file order (a parameter whose group ID matches no group is kept under the group name
    /// `#<id>` and reported in the file's warnings).
    pub params: Vec<Parameter>,
}

impl Parameters {
    /// Looks up `GROUP:NAME` (case-insensitive). When a name occurs twice the later record wins, as in
    /// ezc3d and BTK.
    pub fn get(&self, key: &str) -> Option<&Parameter> {
        let (g, n) = key.split_once(':')?;
        self.params.iter().rev().find(|p| p.group.eq_ignore_ascii_case(g) && p.name.eq_ignore_ascii_case(n))
    }

    /// The group named `name` (case-insensitive).
    pub fn group(&self, name: &str) -> Option<&Group> {
        self.groups.iter().find(|g| g.name.eq_ignore_ascii_case(name))
    }

    /// All parameters of one group, in file order.
    pub fn in_group<'a>(&'a self, group: &'a str) -> impl Iterator<Item = &'a Parameter> + 'a {
        self.params.iter().filter(move |p| p.group.eq_ignore_ascii_case(group))
    }

    /// `GROUP:NAME` as `f64` values (see [`Parameter::reals`]); `None` when absent.
    pub fn reals(&self, key: &str) -> Option<Vec<f64>> {
        self.get(key).map(Parameter::reals)
    }

    /// `GROUP:NAME` as integers (see [`Parameter::ints`]); `None` when absent.
    pub fn ints(&self, key: &str) -> Option<Vec<i64>> {
        self.get(key).map(Parameter::ints)
    }

    /// The first value of a numeric parameter; `None` when absent, empty or character data.
    pub fn real(&self, key: &str) -> Option<f64> {
        self.get(key).and_then(|p| p.reals().first().copied())
    }

    /// `GROUP:NAME` as strings (see [`Parameter::strings`]); `None` when absent.
    pub fn strings(&self, key: &str) -> Option<Vec<String>> {
        self.get(key).map(Parameter::strings)
    }

    /// The first string of a character parameter; `None` when absent or numeric.
    pub fn string(&self, key: &str) -> Option<String> {
        self.get(key).and_then(|p| p.strings().into_iter().next())
    }

    /// A per-item list that C3D splits into `KEY`, `KEY2`, `KEY3`, … once it passes 255 entries
    /// (`POINT:LABELS2`, `ANALOG:SCALE2`, …), concatenated. `None` when `KEY` itself is absent.
    pub fn concat_reals(&self, key: &str) -> Option<Vec<f64>> {
        let mut out = self.reals(key)?;
        for k in 2.. {
            match self.reals(&format!("{key}{k}")) {
                Some(v) => out.extend(v),
                None => break,
            }
        }
        Some(out)
    }

    /// As [`Parameters::concat_reals`], for integers read as stored (signed) and as unsigned words.
    pub fn concat_ints(&self, key: &str, unsigned: bool) -> Option<Vec<i64>> {
        let get = |k: &str| {
            self.get(k).map(|p| if unsigned { p.uints().into_iter().map(|x| x as i64).collect() } else { p.ints() })
        };
        let mut out: Vec<i64> = get(key)?;
        for k in 2.. {
            match get(&format!("{key}{k}")) {
                Some(v) => out.extend(v),
                None => break,
            }
        }
        Some(out)
    }

    /// As [`Parameters::concat_reals`], for strings.
    pub fn concat_strings(&self, key: &str) -> Option<Vec<String>> {
        let mut out = self.strings(key)?;
        for k in 2.. {
            match self.strings(&format!("{key}{k}")) {
                Some(v) => out.extend(v),
                None => break,
            }
        }
        Some(out)
    }
}

/// Parses the parameter section that starts at byte `start` (its 4-byte header included). Every record is read
/// with bounds checks against the file's length; a parameter's data size is checked before it is allocated.
pub(crate) fn parse(b: &Bytes, start: usize, warnings: &mut Vec<String>) -> Result<Parameters> {
    const S: &str = "parameter";
    let mut out = Parameters::default();
    let mut pos = start + 4;
    let mut orphans: Vec<(i8, Parameter)> = Vec::new();
    let declared_end = start + 512 * b.u8(S, "parameter block count", start + 2)? as usize;
    let mut end = pos;
    // Each record takes at least 5 bytes, so the number of records is bounded by the file's length.
    loop {
        if pos >= b.data.len() {
            warnings.push(format!("parameter section runs to the end of the file (byte {pos}) without a last record"));
            break;
        }
        let nlen = b.u8(S, "name length", pos)? as i8;
        if nlen == 0 {
            break;
        }
        let id = b.u8(S, "group/parameter ID", pos + 1)? as i8;
        let n = nlen.unsigned_abs() as usize;
        let name_bytes = b.slice(S, "name", pos + 2, n)?;
        let name = String::from_utf8_lossy(name_bytes).trim_end().to_string();
        let off_pos = pos + 2 + n;
        let offset = b.i16(S, &format!("offset to the record after {name}"), off_pos)?;
        let mut p = off_pos + 2;
        let field = |group: &str| if group.is_empty() { name.clone() } else { format!("{group}:{name}") };
        if id < 0 {
            let dlen = b.u8(S, &format!("description length of group {name}"), p)? as usize;
            let desc = b.slice(S, &format!("description of group {name}"), p + 1, dlen)?;
            out.groups.push(Group { id, name: name.clone(), description: trim(desc), locked: nlen < 0 });
        } else if id > 0 {
            let ty = b.u8(S, &format!("type of parameter {name}"), p)? as i8;
            let nd = b.u8(S, &format!("dimension count of parameter {name}"), p + 1)? as usize;
            p += 2;
            let group_name = out.groups.iter().find(|g| g.id == -id).map(|g| g.name.clone()).unwrap_or_default();
            if nd > 7 {
                return Err(err(b.file, S, field(&group_name), format!("{nd} dimensions, at most 7 are allowed")));
            }
            let dims: Vec<usize> =
                b.slice(S, &format!("dimensions of {name}"), p, nd)?.iter().map(|&d| d as usize).collect();
            p += nd;
            let elem: usize = match ty {
                -1 | 1 => 1,
                2 => 2,
                4 => 4,
                other => {
                    return Err(err(
                        b.file,
                        S,
                        field(&group_name),
                        format!("type {other}: expected -1 (char), 1 (byte), 2 (int16) or 4 (float)"),
                    ));
                }
            };
            let size = dims.iter().try_fold(elem, |a, &d| a.checked_mul(d)).unwrap_or(usize::MAX);
            let raw = b.slice(S, &format!("data of {}", field(&group_name)), p, size)?;
            p += size;
            let value = match ty {
                -1 => ParamValue::Char(raw.to_vec()),
                1 => ParamValue::Byte(raw.to_vec()),
                2 => ParamValue::Int(raw.chunks_exact(2).map(|c| b.processor.i16([c[0], c[1]])).collect()),
                _ => {
                    ParamValue::Float(raw.chunks_exact(4).map(|c| b.processor.f32([c[0], c[1], c[2], c[3]])).collect())
                }
            };
            // A missing description length at the very end of a section is tolerated (some writers omit it).
            let desc = match b.u8(S, "description length", p) {
                Ok(dlen) => {
                    trim(b.slice(S, &format!("description of {}", field(&group_name)), p + 1, dlen as usize)?)
                }
                Err(_) => String::new(),
            };
            let param = Parameter {
                group: group_name.clone(),
                name: name.clone(),
                description: desc,
                locked: nlen < 0,
                dims,
                value,
            };
            if group_name.is_empty() {
                orphans.push((id, param));
            } else {
                out.params.push(param);
            }
        } else {
            return Err(err(b.file, S, format!("byte {}", pos + 1), format!("record {name} has group ID 0")));
        }
        end = end.max(p + 1);
        if offset == 0 {
            break;
        }
        if offset < 0 {
            // A backwards link would loop forever; some writers store the last offset as negative junk.
            warnings.push(format!("parameter record {name} at byte {pos} has a negative offset; section ends there"));
            break;
        }
        pos = off_pos + offset as usize;
    }
    if end > declared_end {
        warnings.push(format!(
            "parameter records run to byte {end}, past the {} blocks the parameter header declares (byte {declared_end}); all are read",
            (declared_end - start) / 512
        ));
    }
    // Parameters may precede their group in the file: attach them now.
    for (id, mut p) in orphans {
        match out.groups.iter().find(|g| g.id == -id) {
            Some(g) => p.group = g.name.clone(),
            None => {
                warnings.push(format!("parameter {} belongs to no group (ID {id})", p.name));
                p.group = format!("#{id}");
            }
        }
        out.params.push(p);
    }
    Ok(out)
}
