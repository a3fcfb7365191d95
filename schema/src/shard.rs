//! A shard K/N of a campaign: the runs with id ≡ K (mod N).

use crate::{MAX_RUNS, SchemaError};

/// A shard K/N: the runs with id ≡ K (mod N). Written and read as "K/N".
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Shard {
    /// K, 0-based.
    pub index: u64,
    /// N.
    pub count: u64,
}

impl Shard {
    /// The whole campaign.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// A shard with 0 ≤ K < N ≤ [`MAX_RUNS`].
    pub fn new(index: u64, count: u64) -> Result<Self, SchemaError> {
        if count == 0 || index >= count {
            return Err(SchemaError::Value(format!(
                "shard {index}/{count}: need 0 ≤ K < N"
            )));
        }
        if count > MAX_RUNS {
            return Err(SchemaError::Value(format!(
                "shard {index}/{count}: N may be at most {MAX_RUNS} (a campaign's largest run count)"
            )));
        }
        Ok(Shard { index, count })
    }

    /// Whether run `id` belongs to this shard.
    pub fn contains(&self, id: u64) -> bool {
        id % self.count == self.index
    }

    /// How many of `runs` runs (ids 0…runs−1) belong to this shard.
    pub fn runs_of(&self, runs: u64) -> u64 {
        if runs > self.index {
            (runs - self.index).div_ceil(self.count)
        } else {
            0
        }
    }

    /// The tag of file names, "K-of-N".
    pub fn tag(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = SchemaError;

    /// Parse "K/N".
    fn from_str(s: &str) -> Result<Self, SchemaError> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| SchemaError::Value(format!("expected a shard K/N, got `{s}`")))?;
        let num = |x: &str, what: &str| {
            x.trim()
                .parse::<u64>()
                .map_err(|_| SchemaError::Value(format!("bad {what} in shard `{s}`")))
        };
        Shard::new(num(k, "K")?, num(n, "N")?)
    }
}

impl serde::Serialize for Shard {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Shard {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_count_and_round_trip() {
        let s: Shard = "3/10".parse().unwrap();
        assert_eq!(
            s,
            Shard {
                index: 3,
                count: 10
            }
        );
        assert_eq!(s.to_string(), "3/10");
        assert_eq!(s.tag(), "3-of-10");
        // Runs 3, 13, …, 93 of 100; 3 and 13 of 20; none of 3.
        assert_eq!(s.runs_of(100), 10);
        assert_eq!(s.runs_of(20), 2);
        assert_eq!(s.runs_of(3), 0);
        assert_eq!(s.runs_of(4), 1);
        assert_eq!((0..100).filter(|&i| s.contains(i)).count(), 10);
        for bad in ["3", "3/3", "a/4", "1/0", "0/1000001", "-1/4", "1/2/3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(json, "\"3/10\"");
        assert_eq!(serde_json::from_str::<Shard>(&json).unwrap(), s);
        assert!(serde_json::from_str::<Shard>("\"5/5\"").is_err());
    }
}
