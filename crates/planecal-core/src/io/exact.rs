//! Fixed-length arrays for the TOML and JSON readers that refuse a wrong length.
//!
//! serde reads `[f64; 3]` as a tuple, and the `toml` crate's tuple access stops after the first
//! three values without complaint, so `normal = [1, 0, 0, 7]` would load as `[1, 0, 0]` (the JSON
//! reader refuses it). A value whose array has the wrong length has no sure meaning, so every
//! fixed-length array in a file goes through these functions (`#[serde(deserialize_with = …)]`):
//! the array is read whole and its length checked, and the error carries the value's position.

use serde::de::{Deserialize, Deserializer};

/// Reads `[T; N]`, refusing any other length.
pub(crate) fn array<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let v = Vec::<T>::deserialize(d)?;
    sized(v)
}

/// [`array`] of an optional field (use with `#[serde(default)]`).
pub(crate) fn optional<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<Vec<T>>::deserialize(d)?.map(sized).transpose()
}

/// An optional `[[T; C]; R]` (e.g. three points of three coordinates), every length checked.
pub(crate) fn optional_matrix<'de, D, T, const R: usize, const C: usize>(d: D) -> Result<Option<[[T; C]; R]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let Some(rows) = Option::<Vec<Vec<T>>>::deserialize(d)? else { return Ok(None) };
    let rows = rows.into_iter().map(sized::<D::Error, T, C>).collect::<Result<Vec<_>, _>>()?;
    sized(rows).map(Some)
}

fn sized<E: serde::de::Error, T, const N: usize>(v: Vec<T>) -> Result<[T; N], E> {
    let len = v.len();
    v.try_into().map_err(|_| E::invalid_length(len, &format!("an array of exactly {N} values").as_str()))
}
