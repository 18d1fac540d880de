//! The log TOC as the client downloads it, and a cache of TOCs by CRC.

use std::collections::HashMap;
use std::sync::Arc;

use swarmdeck_protocol::LogType;

/// One variable of a drone's log TOC.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TocVariable {
    /// Its TOC id.
    pub id: u16,
    /// `group.name`.
    pub name: String,
    /// The storage type the TOC announces.
    pub log_type: LogType,
}

/// A drone's whole log TOC, in id order, with the CRC its GET_INFO reply announced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogToc {
    crc: u32,
    variables: Vec<TocVariable>,
    by_name: HashMap<String, u16>,
}

impl LogToc {
    /// A TOC from its variables (`variables[i].id == i` is expected but not required) and the
    /// CRC the drone announced for it.
    pub fn new(crc: u32, variables: Vec<TocVariable>) -> Self {
        let by_name = variables
            .iter()
            .map(|v| (v.name.clone(), v.id))
            .collect::<HashMap<_, _>>();
        Self {
            crc,
            variables,
            by_name,
        }
    }

    /// The CRC the drone announced (a cache key only: what it covers is the firmware's choice).
    pub fn crc(&self) -> u32 {
        self.crc
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.variables.len()
    }

    /// `true` when the TOC has no variable.
    pub fn is_empty(&self) -> bool {
        self.variables.is_empty()
    }

    /// The variables in id order.
    pub fn variables(&self) -> &[TocVariable] {
        &self.variables
    }

    /// The variable called `name` (`group.name`).
    pub fn find(&self, name: &str) -> Option<&TocVariable> {
        let id = *self.by_name.get(name)?;
        self.variables
            .get(usize::from(id))
            .filter(|v| v.id == id)
            .or_else(|| self.variables.iter().find(|v| v.id == id))
    }
}

/// TOCs already downloaded, by CRC: a client given the cache skips the download when the
/// drone announces a known CRC and variable count. Cloning is cheap (the TOCs are shared).
#[derive(Debug, Clone, Default)]
pub struct TocCache {
    tocs: HashMap<u32, Arc<LogToc>>,
}

impl TocCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The TOC with `crc`, if known.
    pub fn get(&self, crc: u32) -> Option<&Arc<LogToc>> {
        self.tocs.get(&crc)
    }

    /// Adds (or replaces) a TOC under its CRC.
    pub fn insert(&mut self, toc: Arc<LogToc>) {
        self.tocs.insert(toc.crc(), toc);
    }

    /// Number of TOCs held.
    pub fn len(&self) -> usize {
        self.tocs.len()
    }

    /// `true` when nothing is cached.
    pub fn is_empty(&self) -> bool {
        self.tocs.is_empty()
    }
}
