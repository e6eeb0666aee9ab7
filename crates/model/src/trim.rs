//! The trim point: named values in file order.

use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Trim values by name (`airspeed_mps`, `u_mps`, `elevator_rad`, `rpm`, ...), SI units as in
/// flight-log-v1, kept in the order they were written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trim {
    entries: Vec<(String, f64)>,
}

impl Trim {
    /// An empty trim.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets `name` to `value`, replacing an earlier value.
    pub fn set(&mut self, name: &str, value: f64) {
        match self.entries.iter_mut().find(|(n, _)| n == name) {
            Some(entry) => entry.1 = value,
            None => self.entries.push((name.to_owned(), value)),
        }
    }

    /// The value of `name`, if the trim has one.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.entries
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    /// All entries in order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.entries.iter().map(|(n, v)| (n.as_str(), *v))
    }
}

impl Serialize for Trim {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.entries.len()))?;
        for (name, value) in &self.entries {
            map.serialize_entry(name, value)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Trim {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct TrimVisitor;
        impl<'de> Visitor<'de> for TrimVisitor {
            type Value = Trim;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of trim values (name: number)")
            }
            fn visit_map<M: MapAccess<'de>>(self, mut access: M) -> Result<Trim, M::Error> {
                let mut trim = Trim::new();
                while let Some((name, value)) = access.next_entry::<String, f64>()? {
                    trim.set(&name, value);
                }
                Ok(trim)
            }
        }
        deserializer.deserialize_map(TrimVisitor)
    }
}
