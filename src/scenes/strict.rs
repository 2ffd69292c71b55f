//! Points read strictly: serde's arrays take the first two numbers of a longer list and
//! drop the rest without a word; these refuse any length but 2.

use crate::geom::Point;
use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

/// Exactly two numbers.
struct Pair(Point);

impl<'de> Deserialize<'de> for Pair {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        let n = v.len();
        <[f64; 2]>::try_from(v)
            .map(Pair)
            .map_err(|_| D::Error::invalid_length(n, &"an array of length 2"))
    }
}

/// A point: exactly two numbers.
pub fn point<'de, D: Deserializer<'de>>(d: D) -> Result<Point, D::Error> {
    Pair::deserialize(d).map(|p| p.0)
}

/// An optional point.
pub fn opt_point<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Point>, D::Error> {
    Option::<Pair>::deserialize(d).map(|o| o.map(|p| p.0))
}

/// A list of points.
pub fn points<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Point>, D::Error> {
    Vec::<Pair>::deserialize(d).map(|v| v.into_iter().map(|p| p.0).collect())
}

/// A list of closed polylines (rings) of points.
pub fn rings<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<Point>>, D::Error> {
    Vec::<Vec<Pair>>::deserialize(d).map(|v| {
        v.into_iter()
            .map(|r| r.into_iter().map(|p| p.0).collect())
            .collect()
    })
}

/// An optional segment: exactly two points.
pub fn opt_segment<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[Point; 2]>, D::Error> {
    match Option::<Vec<Pair>>::deserialize(d)? {
        None => Ok(None),
        Some(v) if v.len() == 2 => Ok(Some([v[0].0, v[1].0])),
        Some(v) => Err(D::Error::invalid_length(v.len(), &"two points")),
    }
}
