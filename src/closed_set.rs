//! Closed sets of named choices — majorant structures, lookups, integrators — spelled once.
//!
//! A closed set is a field-less enum whose members users type by name: in scene files, on the
//! command line, from other languages. [`ClosedSet`] holds each member's name and a line of
//! help, and [`closed_set_traits!`](crate::closed_set_traits) derives `FromStr`, `Display`,
//! `Serialize` and `Deserialize` from it, so a name is written in exactly one place and every
//! reader and writer agrees on it. `FromStr` is the public way to parse a name; the command line
//! builds its parser and its help from the same table.

/// A field-less enum whose members have names users type.
pub trait ClosedSet: Sized + Copy + PartialEq + 'static {
    /// What one member is, for messages ("majorant structure").
    const WHAT: &'static str;
    /// Every member, in the order help and error messages list them.
    const VARIANTS: &'static [Self];

    /// The member's name, as scene files, the command line and reports spell it.
    fn name(self) -> &'static str;

    /// One line of plain text (no markup) describing the member, for help output.
    fn help(self) -> &'static str;

    /// The member called `name`, exactly (names are case-sensitive).
    fn from_name(name: &str) -> Result<Self, UnknownName> {
        Self::VARIANTS.iter().copied().find(|v| v.name() == name).ok_or_else(|| UnknownName {
            what: Self::WHAT,
            given: name.to_string(),
            accepted: Self::VARIANTS.iter().map(|v| v.name()).collect(),
        })
    }
}

/// A name that is no member of a closed set; the message lists the names accepted.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} '{given}': expected one of {}", accepted.join(", "))]
pub struct UnknownName {
    /// What a member is ("majorant structure").
    pub what: &'static str,
    /// The name given.
    pub given: String,
    /// Every name the set accepts.
    pub accepted: Vec<&'static str>,
}

/// Writes `value` as its name (the body of the derived `Serialize`).
pub fn serialize<T: ClosedSet, S: serde::Serializer>(value: T, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(value.name())
}

/// Reads a name into a member (the body of the derived `Deserialize`); an unknown name is an
/// error listing the accepted ones.
pub fn deserialize<'de, T: ClosedSet, D: serde::Deserializer<'de>>(deserializer: D) -> Result<T, D::Error> {
    struct Name<T>(std::marker::PhantomData<T>);
    impl<T: ClosedSet> serde::de::Visitor<'_> for Name<T> {
        type Value = T;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            let names: Vec<_> = T::VARIANTS.iter().map(|v| v.name()).collect();
            write!(f, "{} as one of {}", T::WHAT, names.join(", "))
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<T, E> {
            T::from_name(v).map_err(E::custom)
        }
    }
    deserializer.deserialize_str(Name(std::marker::PhantomData))
}

/// Implements `FromStr`, `Display`, `Serialize` and `Deserialize` for a type implementing
/// [`ClosedSet`], all through its names (Rust's orphan rule forbids doing it once, generically).
#[macro_export]
macro_rules! closed_set_traits {
    ($t:ty) => {
        impl std::str::FromStr for $t {
            type Err = $crate::closed_set::UnknownName;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                <$t as $crate::closed_set::ClosedSet>::from_name(s)
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::closed_set::ClosedSet::name(*self))
            }
        }
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                $crate::closed_set::serialize(*self, serializer)
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                $crate::closed_set::deserialize(deserializer)
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Fruit {
        Apple,
        BloodOrange,
    }

    impl ClosedSet for Fruit {
        const WHAT: &'static str = "fruit";
        const VARIANTS: &'static [Self] = &[Fruit::Apple, Fruit::BloodOrange];
        fn name(self) -> &'static str {
            match self {
                Fruit::Apple => "apple",
                Fruit::BloodOrange => "blood-orange",
            }
        }
        fn help(self) -> &'static str {
            "a fruit"
        }
    }

    crate::closed_set_traits!(Fruit);

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Basket {
        fruit: Fruit,
    }

    #[test]
    fn names_parse_print_and_round_trip_through_serde() {
        for &f in Fruit::VARIANTS {
            assert_eq!(f.to_string().parse::<Fruit>(), Ok(f));
            let text = toml::to_string(&Basket { fruit: f }).unwrap();
            assert_eq!(text.trim(), format!("fruit = \"{}\"", f.name()));
            assert_eq!(toml::from_str::<Basket>(&text).unwrap(), Basket { fruit: f });
        }
    }

    #[test]
    fn an_unknown_name_lists_the_accepted_ones() {
        let e = "Apple".parse::<Fruit>().unwrap_err();
        assert_eq!(e.to_string(), "unknown fruit 'Apple': expected one of apple, blood-orange");
        let e = toml::from_str::<Basket>("fruit = \"pear\"").unwrap_err().to_string();
        assert!(e.contains("unknown fruit 'pear': expected one of apple, blood-orange"), "{e}");
        let e = toml::from_str::<Basket>("fruit = 3").unwrap_err().to_string();
        assert!(e.contains("expected fruit as one of apple, blood-orange"), "{e}");
    }
}
