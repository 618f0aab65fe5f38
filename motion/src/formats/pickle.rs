//! A data-only reader for the pickles numpy writes when it saves an object array (`np.save` of a dict, as
//! the DuoBox files are): protocols 2 to 5, numbers, strings, bytes, tuples, lists, dicts, and numpy arrays
//! and dtypes.
//!
//! No code runs. A pickle names the functions that rebuild its objects; this reader knows a fixed handful of
//! numpy's and interprets them as data (`numpy.core.multiarray._reconstruct` with the array state of BUILD,
//! `numpy.core.numeric._frombuffer` of protocol 5, `numpy.dtype`, and `_codecs.encode`, which protocol 2
//! uses for bytes), under both numpy 1's `numpy.core` and numpy 2's `numpy._core`. Any other global is an
//! error that names it. Out-of-band buffers (protocol 5 `NEXT_BUFFER`) are not supported.
//!
//! Mutable objects (lists, dicts, arrays, dtypes) are shared through `Rc<RefCell>` while the machine runs,
//! so the memo refers to the very object later opcodes fill in, as in Python; the result is then copied
//! into a plain [`Value`] tree.

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;
use std::rc::Rc;

use ndarray::{ArrayD, IxDyn, ShapeBuilder};

/// Deeper nesting is refused: real data is a few levels deep, and a cyclic pickle would recurse forever.
const MAX_DEPTH: usize = 64;

/// A pickle stream that cannot be decoded: the opcode's byte offset and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("pickle byte {offset}: {reason}")]
pub struct PickleError {
    /// Offset of the opcode at fault in the pickle stream.
    pub offset: usize,
    /// What is wrong at that offset.
    pub reason: String,
}

/// A decoded pickle value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Python's `None`.
    None,
    /// A `bool`.
    Bool(bool),
    /// An `int` that fits in 64 bits.
    Int(i64),
    /// A `float`.
    Float(f64),
    /// A `str`.
    Str(String),
    /// A `bytes` object.
    Bytes(Vec<u8>),
    /// A `tuple`.
    Tuple(Vec<Value>),
    /// A `list`.
    List(Vec<Value>),
    /// Entries in stream order; a key set twice appears twice (the later one is Python's value).
    Dict(Vec<(Value, Value)>),
    /// A `numpy.dtype`.
    Dtype(Dtype),
    /// A `numpy.ndarray`.
    Array(NdArray),
}

impl Value {
    /// Python's name of the value's type, for error messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::None => "None",
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::Bytes(_) => "bytes",
            Value::Tuple(_) => "tuple",
            Value::List(_) => "list",
            Value::Dict(_) => "dict",
            Value::Dtype(_) => "numpy.dtype",
            Value::Array(_) => "numpy.ndarray",
        }
    }
}

/// A numpy dtype without fields: kind letter (`f`, `i`, `u`, `b`, `U`, `O`...), size in bytes, byte order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dtype {
    /// The kind letter: `f` float, `i` signed, `u` unsigned, `b` bool, `U` unicode, `O` object.
    pub kind: char,
    /// Bytes per element (for `U`, 4 per character).
    pub itemsize: usize,
    /// Whether multi-byte elements are stored big-endian.
    pub big_endian: bool,
}

impl Dtype {
    /// The dtype of `numpy.dtype(descr)`, for descriptors like `f4`, `<f8`, `O8`, `U5`.
    fn parse(descr: &str) -> Option<Dtype> {
        let (big_endian, rest) = match descr.as_bytes().first()? {
            b'>' => (true, &descr[1..]),
            b'<' | b'|' | b'=' => (false, &descr[1..]),
            _ => (false, descr),
        };
        let mut chars = rest.chars();
        let kind = chars.next().filter(char::is_ascii_alphabetic)?;
        let digits = chars.as_str();
        let size: usize = if digits.is_empty() && kind == 'O' { 8 } else { digits.parse().ok()? };
        // numpy counts unicode sizes in characters of 4 bytes.
        let itemsize = if kind == 'U' { size.checked_mul(4)? } else { size };
        Some(Dtype { kind, itemsize, big_endian })
    }
}

impl fmt::Display for Dtype {
    /// numpy's `dtype.str`: `<f4`, `>f8`, `|O`, `<U5`.
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let order = if self.kind == 'O' || self.itemsize <= 1 {
            '|'
        } else if self.big_endian {
            '>'
        } else {
            '<'
        };
        match self.kind {
            'O' => write!(f, "|O"),
            'U' => write!(f, "{order}U{}", self.itemsize / 4),
            k => write!(f, "{order}{k}{}", self.itemsize),
        }
    }
}

/// A numpy array: shape, dtype, memory order and its elements (raw bytes, or objects for dtype `O`).
#[derive(Clone, Debug, PartialEq)]
pub struct NdArray {
    /// Length of each axis.
    pub shape: Vec<usize>,
    /// The element type.
    pub dtype: Dtype,
    /// Column-major element order (numpy's `fortran_order`).
    pub fortran: bool,
    /// The elements, in the memory order that `fortran` says.
    pub data: ArrayData,
}

/// The elements of an [`NdArray`].
#[derive(Clone, Debug, PartialEq)]
pub enum ArrayData {
    /// Raw element bytes, for every dtype but `O`.
    Raw(Vec<u8>),
    /// Decoded Python objects, for dtype `O`.
    Objects(Vec<Value>),
}

impl NdArray {
    /// The elements of a float32 or float64 array as float64, in logical (C) order whatever the memory order.
    pub fn to_f64(&self) -> Result<ArrayD<f64>, String> {
        let ArrayData::Raw(raw) = &self.data else {
            return Err(format!("expected a float array, got dtype {}", self.dtype));
        };
        let values: Vec<f64> = match (self.dtype.kind, self.dtype.itemsize, self.dtype.big_endian) {
            ('f', 4, big) => raw.chunks_exact(4).map(|b| f64::from(f32_from(b, big))).collect(),
            ('f', 8, big) => raw.chunks_exact(8).map(|b| f64_from(b, big)).collect(),
            _ => return Err(format!("expected a float32 or float64 array, got dtype {}", self.dtype)),
        };
        let shape = IxDyn(&self.shape);
        let shape = if self.fortran { shape.f() } else { shape.into() };
        ArrayD::from_shape_vec(shape, values).map_err(|e| format!("bad array shape {:?}: {e}", self.shape))
    }
}

fn f32_from(b: &[u8], big_endian: bool) -> f32 {
    let b = [b[0], b[1], b[2], b[3]];
    if big_endian {
        f32::from_be_bytes(b)
    } else {
        f32::from_le_bytes(b)
    }
}

fn f64_from(b: &[u8], big_endian: bool) -> f64 {
    let b = [b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]];
    if big_endian {
        f64::from_be_bytes(b)
    } else {
        f64::from_le_bytes(b)
    }
}

/// Decodes one pickle (everything up to its STOP opcode).
pub fn loads(data: &[u8]) -> Result<Value, PickleError> {
    Machine::new(data).run()
}

/// The globals this reader interprets; everything else is refused.
#[derive(Clone, Copy, Debug)]
enum Global {
    /// `numpy.core.multiarray._reconstruct(ndarray, shape, typecode)`: an empty array that BUILD fills.
    Reconstruct,
    /// `numpy.ndarray`, the class passed to `_reconstruct`.
    NdarrayType,
    /// `numpy.dtype(descr, align, copy)`; BUILD then sets its byte order.
    DtypeType,
    /// `numpy.core.numeric._frombuffer(buffer, dtype, shape, order)`, protocol 5's array form.
    FromBuffer,
    /// `_codecs.encode(str, 'latin1')`, protocol 2's form of a bytes object.
    CodecsEncode,
}

impl Global {
    fn find(module: &str, name: &str) -> Option<Global> {
        let numpy_core = |sub: &str| module == format!("numpy.core.{sub}") || module == format!("numpy._core.{sub}");
        Some(match name {
            "_reconstruct" if numpy_core("multiarray") => Global::Reconstruct,
            "_frombuffer" if numpy_core("numeric") => Global::FromBuffer,
            "ndarray" if module == "numpy" => Global::NdarrayType,
            "dtype" if module == "numpy" => Global::DtypeType,
            "encode" if module == "_codecs" => Global::CodecsEncode,
            _ => return None,
        })
    }
}

/// An array while the machine runs: `_reconstruct` makes an empty int8 array (as numpy does) and BUILD
/// replaces its state.
#[derive(Debug)]
struct ArrayObj {
    shape: Vec<usize>,
    dtype: Dtype,
    fortran: bool,
    /// `Bytes`, or a `List` of the elements of an object array.
    data: Obj,
}

type SharedList = Rc<RefCell<Vec<Obj>>>;
type SharedDict = Rc<RefCell<Vec<(Obj, Obj)>>>;

/// A value on the machine's stack.
#[derive(Clone, Debug)]
enum Obj {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(Rc<str>),
    Bytes(Rc<[u8]>),
    Tuple(Rc<[Obj]>),
    List(SharedList),
    Dict(SharedDict),
    Global(Global),
    Dtype(Rc<RefCell<Dtype>>),
    Array(Rc<RefCell<ArrayObj>>),
}

impl Obj {
    fn type_name(&self) -> &'static str {
        match self {
            Obj::None => "None",
            Obj::Bool(_) => "bool",
            Obj::Int(_) => "int",
            Obj::Float(_) => "float",
            Obj::Str(_) => "str",
            Obj::Bytes(_) => "bytes",
            Obj::Tuple(_) => "tuple",
            Obj::List(_) => "list",
            Obj::Dict(_) => "dict",
            Obj::Global(_) => "global",
            Obj::Dtype(_) => "numpy.dtype",
            Obj::Array(_) => "numpy.ndarray",
        }
    }

    fn as_str(&self) -> Result<&str, String> {
        match self {
            Obj::Str(s) => Ok(s),
            o => Err(format!("expected a str, got {}", o.type_name())),
        }
    }

    fn as_tuple(&self) -> Result<&[Obj], String> {
        match self {
            Obj::Tuple(t) => Ok(t),
            o => Err(format!("expected a tuple, got {}", o.type_name())),
        }
    }

    fn as_dtype(&self) -> Result<Dtype, String> {
        match self {
            Obj::Dtype(d) => Ok(*d.borrow()),
            o => Err(format!("expected a numpy.dtype, got {}", o.type_name())),
        }
    }

    fn as_bool(&self) -> Result<bool, String> {
        match self {
            Obj::Bool(b) => Ok(*b),
            Obj::Int(i) => Ok(*i != 0),
            o => Err(format!("expected a bool, got {}", o.type_name())),
        }
    }

    fn as_shape(&self) -> Result<Vec<usize>, String> {
        self.as_tuple()?
            .iter()
            .map(|d| match d {
                Obj::Int(n) if *n >= 0 => Ok(*n as usize),
                o => Err(format!("bad array dimension {o:?}")),
            })
            .collect()
    }

    /// The plain value, copied out of the shared cells. Each copy is charged to `budget` (bytes): a pickle
    /// can reference one object from many places (a list holding the same list twice, nested 60 deep), which
    /// the copy would multiply without bound.
    fn freeze(&self, depth: usize, budget: &mut usize) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return Err(format!("nesting deeper than {MAX_DEPTH} (a cyclic pickle?)"));
        }
        let payload = match self {
            Obj::Str(s) => s.len(),
            Obj::Bytes(b) => b.len(),
            _ => 0,
        };
        *budget = budget
            .checked_sub(std::mem::size_of::<Value>() + payload)
            .ok_or("the objects it references expand to more than 16 times its size (shared references)")?;
        let all =
            |items: &[Obj], budget: &mut usize| items.iter().map(|o| o.freeze(depth + 1, budget)).collect::<Result<Vec<_>, _>>();
        Ok(match self {
            Obj::None => Value::None,
            Obj::Bool(b) => Value::Bool(*b),
            Obj::Int(i) => Value::Int(*i),
            Obj::Float(x) => Value::Float(*x),
            Obj::Str(s) => Value::Str(s.to_string()),
            Obj::Bytes(b) => Value::Bytes(b.to_vec()),
            Obj::Tuple(t) => Value::Tuple(all(t, budget)?),
            Obj::List(l) => Value::List(all(&l.borrow(), budget)?),
            Obj::Dict(d) => Value::Dict(
                d.borrow()
                    .iter()
                    .map(|(k, v)| Ok((k.freeze(depth + 1, budget)?, v.freeze(depth + 1, budget)?)))
                    .collect::<Result<_, String>>()?,
            ),
            Obj::Global(g) => return Err(format!("{g:?} is a function, not data")),
            Obj::Dtype(d) => Value::Dtype(*d.borrow()),
            Obj::Array(a) => {
                let a = a.borrow();
                let data = match &a.data {
                    Obj::Bytes(b) => {
                        *budget = budget.checked_sub(b.len()).ok_or("its arrays expand to more than 16 times its size")?;
                        ArrayData::Raw(b.to_vec())
                    }
                    Obj::List(l) => ArrayData::Objects(all(&l.borrow(), budget)?),
                    o => return Err(format!("array data is a {}", o.type_name())),
                };
                Value::Array(NdArray { shape: a.shape.clone(), dtype: a.dtype, fortran: a.fortran, data })
            }
        })
    }
}

/// How many bytes the plain copy of a pickle of `input_len` bytes may take: real pickles copy each object
/// once, about their own size.
fn freeze_budget(input_len: usize) -> usize {
    (1 << 20) + input_len.saturating_mul(16)
}

/// Number of elements of `shape`, `None` on overflow.
fn element_count(shape: &[usize]) -> Option<usize> {
    shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d))
}

/// Checks that `data` holds exactly the elements of `shape` and `dtype`.
fn check_array_data(shape: &[usize], dtype: Dtype, data: &Obj) -> Result<(), String> {
    let count = element_count(shape).ok_or("array size overflows")?;
    let (got, want) = match (dtype.kind, data) {
        ('O', Obj::List(l)) => (l.borrow().len(), count),
        ('O', o) => return Err(format!("object array data is a {}", o.type_name())),
        (_, Obj::Bytes(b)) => (b.len(), count.checked_mul(dtype.itemsize).ok_or("array size overflows")?),
        (_, o) => return Err(format!("array data is a {}", o.type_name())),
    };
    if got != want {
        return Err(format!("array of shape {shape:?} and dtype {dtype} needs {want} data items, got {got}"));
    }
    Ok(())
}

struct Machine<'a> {
    input: &'a [u8],
    pos: usize,
    stack: Vec<Obj>,
    /// The stacks below each MARK.
    metastack: Vec<Vec<Obj>>,
    memo: HashMap<usize, Obj>,
}

impl<'a> Machine<'a> {
    fn new(input: &'a [u8]) -> Self {
        Machine { input, pos: 0, stack: Vec::new(), metastack: Vec::new(), memo: HashMap::new() }
    }

    fn run(mut self) -> Result<Value, PickleError> {
        loop {
            let at = self.pos;
            let fail = |reason: String| PickleError { offset: at, reason };
            let op = self.take(1).map_err(fail)?[0];
            if op == b'.' {
                let top = self.pop().map_err(fail)?;
                return top.freeze(0, &mut freeze_budget(self.input.len())).map_err(fail);
            }
            self.step(op).map_err(fail)?;
        }
    }

    fn step(&mut self, op: u8) -> Result<(), String> {
        match op {
            0x80 => drop(self.take(1)?), // PROTO: versions 2 to 5 decode the same way here
            0x95 => drop(self.take(8)?), // FRAME: only a read-ahead hint
            b'c' => {
                let module = self.line()?;
                let name = self.line()?;
                self.push_global(&module, &name)?;
            }
            0x93 => {
                let name = self.pop()?;
                let module = self.pop()?;
                self.push_global(module.as_str()?, name.as_str()?)?;
            }
            b'X' => self.push_str(4)?,
            0x8c => self.push_str(1)?,
            0x8d => self.push_str(8)?,
            b'B' => self.push_bytes(4)?,
            b'C' => self.push_bytes(1)?,
            0x8e | 0x96 => self.push_bytes(8)?, // BINBYTES8, BYTEARRAY8
            b'J' => {
                let b = self.take(4)?;
                self.stack.push(Obj::Int(i32::from_le_bytes([b[0], b[1], b[2], b[3]]).into()));
            }
            b'K' => self.push_uint(1)?,
            b'M' => self.push_uint(2)?,
            0x8a => {
                let n = self.uint(1)?;
                let value = long_from_le(self.take(n)?)?;
                self.stack.push(Obj::Int(value));
            }
            b'G' => {
                let b = self.take(8)?;
                self.stack.push(Obj::Float(f64_from(b, true)));
            }
            b'N' => self.stack.push(Obj::None),
            0x88 => self.stack.push(Obj::Bool(true)),
            0x89 => self.stack.push(Obj::Bool(false)),
            b'(' => self.metastack.push(std::mem::take(&mut self.stack)),
            b't' => {
                let items = self.pop_mark()?;
                self.stack.push(Obj::Tuple(items.into()));
            }
            b')' => self.stack.push(Obj::Tuple(Rc::new([]))),
            0x85..=0x87 => {
                let n = usize::from(op - 0x84);
                let at = self.stack.len().checked_sub(n).ok_or("stack underflow")?;
                let items = self.stack.split_off(at);
                self.stack.push(Obj::Tuple(items.into()));
            }
            b']' => self.stack.push(Obj::List(Rc::default())),
            b'a' => {
                let item = self.pop()?;
                self.list_on_top()?.borrow_mut().push(item);
            }
            b'e' => {
                let items = self.pop_mark()?;
                self.list_on_top()?.borrow_mut().extend(items);
            }
            b'}' => self.stack.push(Obj::Dict(Rc::default())),
            b's' => {
                let value = self.pop()?;
                let key = self.pop()?;
                self.dict_on_top()?.borrow_mut().push((key, value));
            }
            b'u' => {
                let items = self.pop_mark()?;
                if items.len() % 2 != 0 {
                    return Err("SETITEMS with an odd number of items".into());
                }
                let mut pairs = items.into_iter();
                let dict = self.dict_on_top()?;
                let mut dict = dict.borrow_mut();
                while let (Some(k), Some(v)) = (pairs.next(), pairs.next()) {
                    dict.push((k, v));
                }
            }
            b'q' => self.put(1)?,
            b'r' => self.put(4)?,
            0x94 => self.memoize(self.memo.len())?,
            b'h' => self.get(1)?,
            b'j' => self.get(4)?,
            b'R' | 0x81 => {
                // REDUCE calls f(*args); NEWOBJ calls cls.__new__(cls, *args), the same for numpy.dtype.
                let args = self.pop()?;
                let callable = self.pop()?;
                let result = call(&callable, args.as_tuple()?)?;
                self.stack.push(result);
            }
            b'b' => {
                let state = self.pop()?;
                let target = self.stack.last().ok_or("stack underflow")?;
                build(target, &state)?;
            }
            op => {
                return Err(format!("opcode {op:#04x} is not supported (only pickle protocols 2 to 5 of numpy data)"))
            }
        }
        Ok(())
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.input.len()).ok_or("truncated pickle")?;
        let bytes = &self.input[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }

    /// An unsigned little-endian integer of `width` bytes (1, 2, 4 or 8), the length and index arguments.
    fn uint(&mut self, width: usize) -> Result<usize, String> {
        let mut buf = [0u8; 8];
        buf[..width].copy_from_slice(self.take(width)?);
        usize::try_from(u64::from_le_bytes(buf)).map_err(|_| "length does not fit in memory".into())
    }

    /// A newline-terminated text argument (of GLOBAL).
    fn line(&mut self) -> Result<String, String> {
        let rest = &self.input[self.pos..];
        let n = rest.iter().position(|&b| b == b'\n').ok_or("truncated pickle")?;
        let text = std::str::from_utf8(&rest[..n]).map_err(|_| "GLOBAL name is not UTF-8")?.to_string();
        self.pos += n + 1;
        Ok(text)
    }

    /// BININT1, BININT2: an unsigned integer of `width` bytes.
    fn push_uint(&mut self, width: usize) -> Result<(), String> {
        let value = self.uint(width)?;
        self.stack.push(Obj::Int(value as i64));
        Ok(())
    }

    /// A UTF-8 string after its length of `width` bytes.
    fn push_str(&mut self, width: usize) -> Result<(), String> {
        let len = self.uint(width)?;
        let text = std::str::from_utf8(self.take(len)?).map_err(|_| "string is not valid UTF-8")?;
        self.stack.push(Obj::Str(text.into()));
        Ok(())
    }

    /// A bytes object after its length of `width` bytes.
    fn push_bytes(&mut self, width: usize) -> Result<(), String> {
        let len = self.uint(width)?;
        let bytes = self.take(len)?;
        self.stack.push(Obj::Bytes(bytes.into()));
        Ok(())
    }

    fn push_global(&mut self, module: &str, name: &str) -> Result<(), String> {
        let global = Global::find(module, name).ok_or_else(|| {
            format!("global `{module}.{name}` is not supported (only numpy arrays and dtypes are read)")
        })?;
        self.stack.push(Obj::Global(global));
        Ok(())
    }

    fn pop(&mut self) -> Result<Obj, String> {
        self.stack.pop().ok_or_else(|| "stack underflow".into())
    }

    /// The items pushed since the last MARK, which is removed.
    fn pop_mark(&mut self) -> Result<Vec<Obj>, String> {
        let below = self.metastack.pop().ok_or("no MARK on the stack")?;
        Ok(std::mem::replace(&mut self.stack, below))
    }

    fn list_on_top(&self) -> Result<SharedList, String> {
        match self.stack.last() {
            Some(Obj::List(l)) => Ok(l.clone()),
            other => Err(format!("APPEND to a {}", other.map_or("empty stack", Obj::type_name))),
        }
    }

    fn dict_on_top(&self) -> Result<SharedDict, String> {
        match self.stack.last() {
            Some(Obj::Dict(d)) => Ok(d.clone()),
            other => Err(format!("SETITEM on a {}", other.map_or("empty stack", Obj::type_name))),
        }
    }

    /// BINPUT, LONG_BINPUT: memoize the top of the stack under an index of `width` bytes.
    fn put(&mut self, width: usize) -> Result<(), String> {
        let index = self.uint(width)?;
        self.memoize(index)
    }

    fn memoize(&mut self, index: usize) -> Result<(), String> {
        let top = self.stack.last().ok_or("memoizing an empty stack")?.clone();
        self.memo.insert(index, top);
        Ok(())
    }

    /// BINGET, LONG_BINGET: push the memo entry whose index has `width` bytes.
    fn get(&mut self, width: usize) -> Result<(), String> {
        let index = self.uint(width)?;
        let obj = self.memo.get(&index).ok_or_else(|| format!("memo entry {index} was never stored"))?.clone();
        self.stack.push(obj);
        Ok(())
    }
}

/// A little-endian two's-complement integer of LONG1, at most 64 bits.
fn long_from_le(bytes: &[u8]) -> Result<i64, String> {
    if bytes.len() > 8 {
        return Err(format!("integer of {} bytes does not fit in 64 bits", bytes.len()));
    }
    let negative = bytes.last().is_some_and(|&b| b & 0x80 != 0);
    let mut buf = [if negative { 0xff } else { 0 }; 8];
    buf[..bytes.len()].copy_from_slice(bytes);
    Ok(i64::from_le_bytes(buf))
}

/// REDUCE / NEWOBJ on one of the known globals.
fn call(callable: &Obj, args: &[Obj]) -> Result<Obj, String> {
    let Obj::Global(global) = callable else {
        return Err(format!("calling a {}", callable.type_name()));
    };
    match (global, args) {
        (Global::Reconstruct, [Obj::Global(Global::NdarrayType), _shape, _typecode]) => {
            let empty = ArrayObj {
                shape: vec![0],
                dtype: Dtype { kind: 'i', itemsize: 1, big_endian: false },
                fortran: false,
                data: Obj::Bytes(Rc::new([])),
            };
            Ok(Obj::Array(Rc::new(RefCell::new(empty))))
        }
        (Global::DtypeType, [descr, ..]) => {
            let descr = descr.as_str()?;
            let dtype = Dtype::parse(descr).ok_or_else(|| format!("unsupported numpy dtype '{descr}'"))?;
            Ok(Obj::Dtype(Rc::new(RefCell::new(dtype))))
        }
        (Global::FromBuffer, [data @ Obj::Bytes(_), dtype, shape, order]) => {
            let array = ArrayObj {
                shape: shape.as_shape()?,
                dtype: dtype.as_dtype()?,
                fortran: order.as_str()? == "F",
                data: data.clone(),
            };
            check_array_data(&array.shape, array.dtype, &array.data)?;
            Ok(Obj::Array(Rc::new(RefCell::new(array))))
        }
        (Global::CodecsEncode, [Obj::Str(text), Obj::Str(codec)]) if &**codec == "latin1" => {
            let bytes = text
                .chars()
                .map(|c| {
                    u8::try_from(u32::from(c)).map_err(|_| "latin1 text with a character above U+00FF".to_string())
                })
                .collect::<Result<Vec<u8>, _>>()?;
            Ok(Obj::Bytes(bytes.into()))
        }
        (g, args) => Err(format!("unexpected arguments to {g:?}: {}", type_names(args))),
    }
}

/// BUILD: numpy's `__setstate__` of an array or a dtype.
fn build(target: &Obj, state: &Obj) -> Result<(), String> {
    match target {
        Obj::Array(array) => {
            // (version, shape, dtype, is_fortran, data), or the older form without the version.
            let (shape, dtype, fortran, data) = match state.as_tuple()? {
                [_, s, d, f, data] | [s, d, f, data] => (s.as_shape()?, d.as_dtype()?, f.as_bool()?, data),
                other => return Err(format!("array state of {} items", other.len())),
            };
            check_array_data(&shape, dtype, data)?;
            *array.borrow_mut() = ArrayObj { shape, dtype, fortran, data: data.clone() };
            Ok(())
        }
        Obj::Dtype(dtype) => {
            // (version, byteorder, subarray, names, fields, elsize, alignment, flags[, metadata])
            let state = state.as_tuple()?;
            let (Some(order), Some(subarray), Some(names)) = (state.get(1), state.get(2), state.get(3)) else {
                return Err(format!("dtype state of {} items", state.len()));
            };
            if !matches!((subarray, names), (Obj::None, Obj::None)) {
                return Err("structured or sub-array dtypes are not supported".into());
            }
            dtype.borrow_mut().big_endian = order.as_str()? == ">";
            Ok(())
        }
        other => Err(format!("BUILD on a {}", other.type_name())),
    }
}

fn type_names(args: &[Obj]) -> String {
    let names: Vec<&str> = args.iter().map(Obj::type_name).collect();
    format!("({})", names.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pickle.dumps(np.array([[1.5, -2.0, 3.25]], dtype='<f4'), protocol=2)` from numpy 2.4.
    const F32_PROTOCOL_2: &[u8] = b"\x80\x02cnumpy._core.multiarray\n_reconstruct\nq\x00cnumpy\nndarray\nq\x01K\x00\x85q\x02c_codecs\nencode\nq\x03X\x01\x00\x00\x00bq\x04X\x06\x00\x00\x00latin1q\x05\x86q\x06Rq\x07\x87q\x08Rq\t(K\x01K\x01K\x03\x86q\ncnumpy\ndtype\nq\x0bX\x02\x00\x00\x00f4q\x0c\x89\x88\x87q\x0dRq\x0e(K\x03X\x01\x00\x00\x00<q\x0fNNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tq\x10b\x89h\x03X\x0e\x00\x00\x00\x00\x00\xc3\x80?\x00\x00\x00\xc3\x80\x00\x00P@q\x11h\x05\x86q\x12Rq\x13tq\x14b.";

    /// `pickle.dumps(np.array([[1., 2.], [3., 4.]], order='F'), protocol=5)` from numpy 2.4 (`_frombuffer`).
    const F64_FORTRAN_PROTOCOL_5: &[u8] = b"\x80\x05\x95\x96\x00\x00\x00\x00\x00\x00\x00\x8c\x13numpy._core.numeric\x94\x8c\x0b_frombuffer\x94\x93\x94(\x96 \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0?\x00\x00\x00\x00\x00\x00\x08@\x00\x00\x00\x00\x00\x00\x00@\x00\x00\x00\x00\x00\x00\x10@\x94\x8c\x05numpy\x94\x8c\x05dtype\x94\x93\x94\x8c\x02f8\x94\x89\x88\x87\x94R\x94(K\x03\x8c\x01<\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94bK\x02K\x02\x86\x94\x8c\x01F\x94t\x94R\x94.";

    /// `pickle.dumps(np.array([1.0, 2.0], dtype='>f8'), protocol=3)` from numpy 2.4 (BINBYTES data).
    const BIG_ENDIAN_F64_PROTOCOL_3: &[u8] = b"\x80\x03cnumpy._core.multiarray\n_reconstruct\nq\x00cnumpy\nndarray\nq\x01K\x00\x85q\x02C\x01bq\x03\x87q\x04Rq\x05(K\x01K\x02\x85q\x06cnumpy\ndtype\nq\x07X\x02\x00\x00\x00f8q\x08\x89\x88\x87q\tRq\n(K\x03X\x01\x00\x00\x00>q\x0bNNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tq\x0cb\x89C\x10?\xf0\x00\x00\x00\x00\x00\x00@\x00\x00\x00\x00\x00\x00\x00q\x0dtq\x0eb.";

    /// `pickle.dumps({'a': ((None, 0, -3, 2**40, 0.5), True)}, protocol=4)`.
    const SCALARS_PROTOCOL_4: &[u8] = b"\x80\x04\x95'\x00\x00\x00\x00\x00\x00\x00}\x94\x8c\x01a\x94(NK\x00J\xfd\xff\xff\xff\x8a\x06\x00\x00\x00\x00\x00\x01G?\xe0\x00\x00\x00\x00\x00\x00t\x94\x88\x86\x94s.";

    /// `data` with every occurrence of `from` replaced by `to`.
    fn replaced(data: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        let mut i = 0;
        while i < data.len() {
            if data[i..].starts_with(from) {
                out.extend_from_slice(to);
                i += from.len();
            } else {
                out.push(data[i]);
                i += 1;
            }
        }
        out
    }

    fn array(value: Value) -> NdArray {
        match value {
            Value::Array(a) => a,
            other => panic!("expected an array, got {other:?}"),
        }
    }

    #[test]
    fn protocol_2_float32_array_with_codecs_bytes() {
        let a = array(loads(F32_PROTOCOL_2).unwrap());
        assert_eq!(a.shape, vec![1, 3]);
        assert_eq!(a.dtype.to_string(), "<f4");
        assert_eq!(a.to_f64().unwrap().iter().copied().collect::<Vec<_>>(), vec![1.5, -2.0, 3.25]);
    }

    #[test]
    fn numpy_1_module_names_read_the_same() {
        let numpy_1 = replaced(F32_PROTOCOL_2, b"numpy._core.", b"numpy.core.");
        assert_ne!(numpy_1, F32_PROTOCOL_2);
        assert_eq!(loads(&numpy_1).unwrap(), loads(F32_PROTOCOL_2).unwrap());
    }

    #[test]
    fn protocol_5_fortran_float64_array() {
        let a = array(loads(F64_FORTRAN_PROTOCOL_5).unwrap());
        assert!(a.fortran);
        let values = a.to_f64().unwrap();
        assert_eq!(values[[0, 1]], 2.0);
        assert_eq!(values[[1, 0]], 3.0);
        assert_eq!(values.iter().copied().collect::<Vec<_>>(), vec![1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn protocol_3_big_endian_float64_array() {
        let a = array(loads(BIG_ENDIAN_F64_PROTOCOL_3).unwrap());
        assert_eq!(a.dtype.to_string(), ">f8");
        assert_eq!(a.to_f64().unwrap().iter().copied().collect::<Vec<_>>(), vec![1.0, 2.0]);
    }

    #[test]
    fn scalars_tuples_and_dicts() {
        let Value::Dict(entries) = loads(SCALARS_PROTOCOL_4).unwrap() else { panic!("not a dict") };
        assert_eq!(entries.len(), 1);
        assert_eq!(entries[0].0, Value::Str("a".into()));
        let numbers =
            Value::Tuple(vec![Value::None, Value::Int(0), Value::Int(-3), Value::Int(1 << 40), Value::Float(0.5)]);
        assert_eq!(entries[0].1, Value::Tuple(vec![numbers, Value::Bool(true)]));
    }

    #[test]
    fn memo_shares_the_object_later_opcodes_fill() {
        // EMPTY_LIST, MEMOIZE, BINGET 0 (the same list again), BININT1 7, APPEND, TUPLE2: ([7], [7]).
        let pickle = b"\x80\x04]\x94h\x00K\x07a\x86.";
        let seven = Value::List(vec![Value::Int(7)]);
        assert_eq!(loads(pickle).unwrap(), Value::Tuple(vec![seven.clone(), seven]));
    }

    #[test]
    fn other_globals_are_refused_by_name() {
        let pickle = b"\x80\x02cos\nsystem\nX\x02\x00\x00\x00lsR.";
        let err = loads(pickle).unwrap_err();
        assert!(err.reason.contains("`os.system`"), "{err}");
        assert_eq!(err.offset, 2);
    }

    #[test]
    fn array_data_must_fill_its_shape() {
        // Shape (1, 4) with the 12 bytes of three floats.
        let short = replaced(F32_PROTOCOL_2, b"K\x01K\x03\x86", b"K\x01K\x04\x86");
        let err = loads(&short).unwrap_err();
        assert!(err.reason.contains("needs 16 data items, got 12"), "{err}");
    }

    #[test]
    fn malformed_input_is_an_error_not_a_panic() {
        let cases: [&[u8]; 8] = [
            b"",
            b"\x80",
            b"\x80\x02X\xff\xff\xff\xff",
            b"\x80\x02t.",
            b"\x80\x02a.",
            b"\x80\x02h\x03.",
            b"\x80\x02I1\n.",
            b"\x80\x02K\x01",
        ];
        for bad in cases {
            assert!(loads(bad).is_err(), "{bad:?}");
        }
        for cut in 0..F32_PROTOCOL_2.len() {
            assert!(loads(&F32_PROTOCOL_2[..cut]).is_err());
        }
    }

    #[test]
    fn cyclic_list_is_refused() {
        // l = []; l.append(l)
        let pickle = b"\x80\x04]\x94h\x00a.";
        assert!(loads(pickle).unwrap_err().reason.contains("nesting"));
    }

    #[test]
    fn shared_references_cannot_multiply_the_copy() {
        // t0 = []; t(k+1) = (tk, tk), 40 levels: 80 bytes of pickle that would copy 2^40 objects.
        let mut pickle = b"\x80\x04]\x94".to_vec();
        for k in 0..40u8 {
            pickle.extend([b'h', k, b'h', k, 0x86, 0x94]);
        }
        pickle.push(b'.');
        let err = loads(&pickle).unwrap_err();
        assert!(err.reason.contains("more than 16 times its size"), "{err}");
        // The same shape a few levels deep is ordinary data.
        let mut small = b"\x80\x04]\x94".to_vec();
        for k in 0..4u8 {
            small.extend([b'h', k, b'h', k, 0x86, 0x94]);
        }
        small.push(b'.');
        assert!(loads(&small).is_ok());
    }
}
