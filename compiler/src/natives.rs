//! Functions implemented in Rust by the host and called from specs by name.
//!
//! A spec declares `native fn ik(target: pose3) -> vec[6]`; the compiler checks the declaration
//! against the signature registered here and binds the call. `ivntr-domains` registers the
//! bundled natives; a library user may register more.

use crate::types::Ty;
use crate::value::Value;

/// The Rust side of a native: arguments in declaration order, a value or an error message.
pub type NativeFn = fn(&[Value]) -> Result<Value, String>;

/// A registered native.
#[derive(Clone, Debug)]
pub struct NativeSpec {
    /// The name specs call it by.
    pub name: &'static str,
    /// Parameter types (object types are not allowed: natives see values only).
    pub params: Vec<Ty>,
    /// Result type.
    pub ret: Ty,
    /// The implementation.
    pub func: NativeFn,
    /// One line for `docs/language.md` and diagnostics.
    pub doc: &'static str,
}

/// The natives a spec may declare.
#[derive(Clone, Debug, Default)]
pub struct Natives {
    specs: Vec<NativeSpec>,
}

impl Natives {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }
    /// Registers a native; a later registration of the same name replaces the earlier one.
    pub fn register(&mut self, spec: NativeSpec) {
        match self.specs.iter_mut().find(|s| s.name == spec.name) {
            Some(s) => *s = spec,
            None => self.specs.push(spec),
        }
    }
    /// Looks a native up by name.
    pub fn get(&self, name: &str) -> Option<(usize, &NativeSpec)> {
        self.specs.iter().enumerate().find(|(_, s)| s.name == name)
    }
    /// All registered natives.
    pub fn iter(&self) -> impl Iterator<Item = &NativeSpec> {
        self.specs.iter()
    }
}
