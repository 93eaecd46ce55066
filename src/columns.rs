//! Column storage for the particle store: f64 columns aligned to 64 bytes and padded to a
//! multiple of eight values (one AVX-512 register), and 3-vectors kept as three such columns.
//!
//! The padding lanes are always zero and never part of the column's length; they let a kernel
//! load a full vector at the end of a column without reading outside the allocation.

use crate::math::Vec3;
use serde::{Deserialize, Serialize};
use std::ops::{Deref, DerefMut};

/// Values per block: the widest vector the kernels use (AVX-512, eight f64).
pub const LANES: usize = 8;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
struct Block([f64; LANES]);

/// A column of f64, 64-byte aligned and zero-padded to a multiple of [`LANES`].
#[derive(Clone, Default, PartialEq)]
pub struct Column {
    blocks: Vec<Block>,
    len: usize,
}

impl Column {
    /// An empty column.
    pub fn new() -> Column {
        Column::default()
    }

    /// A column of `n` copies of `x`.
    pub fn from_elem(x: f64, n: usize) -> Column {
        let mut c = Column::new();
        c.resize(n, x);
        c
    }

    /// Appends a value.
    pub fn push(&mut self, x: f64) {
        if self.len == self.blocks.len() * LANES {
            self.blocks.push(Block::default());
        }
        let l = self.len;
        self.blocks[l / LANES].0[l % LANES] = x;
        self.len += 1;
    }

    /// Removes every value (keeping the capacity).
    pub fn clear(&mut self) {
        self.blocks.clear();
        self.len = 0;
    }

    /// Resizes to `n` values, new ones `x`; the padding stays zero.
    pub fn resize(&mut self, n: usize, x: f64) {
        if n < self.len {
            self.len = n;
            let nb = n.div_ceil(LANES);
            self.blocks.truncate(nb);
            if let Some(b) = self.blocks.last_mut() {
                for v in &mut b.0[n - (nb - 1) * LANES..] {
                    *v = 0.0;
                }
            }
        } else {
            while self.len < n {
                self.push(x);
            }
        }
    }

    /// The values followed by the zero padding: a multiple of [`LANES`] long.
    pub fn padded(&self) -> &[f64] {
        // SAFETY: `Block` is `repr(C)` of `LANES` f64, so the blocks are `LANES * len` f64.
        unsafe {
            std::slice::from_raw_parts(
                self.blocks.as_ptr() as *const f64,
                self.blocks.len() * LANES,
            )
        }
    }
}

impl Deref for Column {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.padded()[..self.len]
    }
}

impl DerefMut for Column {
    fn deref_mut(&mut self) -> &mut [f64] {
        // SAFETY: as in `padded`; `len` <= the blocks' values.
        unsafe { std::slice::from_raw_parts_mut(self.blocks.as_mut_ptr() as *mut f64, self.len) }
    }
}

impl std::fmt::Debug for Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl FromIterator<f64> for Column {
    fn from_iter<I: IntoIterator<Item = f64>>(it: I) -> Column {
        let mut c = Column::new();
        for x in it {
            c.push(x);
        }
        c
    }
}

impl Serialize for Column {
    /// As a plain list of f64 (the layout of `Vec<f64>`).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (**self).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Column {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Column, D::Error> {
        Ok(Vec::<f64>::deserialize(d)?.into_iter().collect())
    }
}

/// 3-vectors as three [`Column`]s (x, y, z); serialised as a list of [`Vec3`], the layout
/// of `Vec<Vec3>`, so files written before the columns still load.
#[derive(Clone, Default, PartialEq)]
pub struct Vec3Column {
    /// x components.
    pub x: Column,
    /// y components.
    pub y: Column,
    /// z components.
    pub z: Column,
}

impl Vec3Column {
    /// An empty column.
    pub fn new() -> Vec3Column {
        Vec3Column::default()
    }
    /// Number of vectors.
    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Vector `i`.
    #[inline]
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }
    /// Sets vector `i`.
    #[inline]
    pub fn set(&mut self, i: usize, v: Vec3) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }
    /// Appends a vector.
    pub fn push(&mut self, v: Vec3) {
        self.x.push(v.x);
        self.y.push(v.y);
        self.z.push(v.z);
    }
    /// Removes every vector.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
    }
    /// Resizes to `n` vectors, new ones `v`.
    pub fn resize(&mut self, n: usize, v: Vec3) {
        self.x.resize(n, v.x);
        self.y.resize(n, v.y);
        self.z.resize(n, v.z);
    }
    /// The vectors in order.
    pub fn iter(&self) -> impl Iterator<Item = Vec3> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }
    /// The vectors as a list.
    pub fn to_vec(&self) -> Vec<Vec3> {
        self.iter().collect()
    }
    /// Whether the three columns have the same length.
    pub fn is_consistent(&self) -> bool {
        self.y.len() == self.x.len() && self.z.len() == self.x.len()
    }
}

impl std::fmt::Debug for Vec3Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl FromIterator<Vec3> for Vec3Column {
    fn from_iter<I: IntoIterator<Item = Vec3>>(it: I) -> Vec3Column {
        let mut c = Vec3Column::new();
        for v in it {
            c.push(v);
        }
        c
    }
}

impl From<Vec<Vec3>> for Vec3Column {
    fn from(v: Vec<Vec3>) -> Vec3Column {
        v.into_iter().collect()
    }
}

impl Serialize for Vec3Column {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.len()))?;
        for v in self.iter() {
            seq.serialize_element(&v)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for Vec3Column {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Vec3Column, D::Error> {
        Ok(Vec::<Vec3>::deserialize(d)?.into())
    }
}

/// A column of slots (the spheres or walls a contact list names) that knows, since it last
/// changed, one more than its largest entry: the batched kernels load through these entries
/// without bounds checks, and [`IndexColumn::all_below`] proves them in range with one scan
/// after each change (a neighbour rebuild, a renumbering, an edit) and none on the passes in
/// between. Reading is through `Deref` to `[u32]`; every way to change the entries (`DerefMut`,
/// [`IndexColumn::swap_vec`], assignment) forgets the bound. Serialised as a plain list of u32.
#[derive(Clone, Default)]
pub struct IndexColumn {
    v: Vec<u32>,
    /// 1 + the largest entry (0 when empty), if known since the last change.
    bound: Option<u64>,
}

impl IndexColumn {
    /// Whether every entry is below `n`: the known bound, or one scan that makes it known.
    pub fn all_below(&mut self, n: usize) -> bool {
        let v = &self.v;
        let bound = *self
            .bound
            .get_or_insert_with(|| v.iter().max().map_or(0, |&m| m as u64 + 1));
        bound <= n as u64
    }

    /// Swaps the entries with `other`'s (a rebuilt list in scratch space; no allocation).
    pub fn swap_vec(&mut self, other: &mut Vec<u32>) {
        std::mem::swap(&mut self.v, other);
        self.bound = None;
    }
}

impl Deref for IndexColumn {
    type Target = [u32];
    fn deref(&self) -> &[u32] {
        &self.v
    }
}

impl DerefMut for IndexColumn {
    fn deref_mut(&mut self) -> &mut [u32] {
        self.bound = None;
        &mut self.v
    }
}

impl PartialEq for IndexColumn {
    /// The same entries (whether the bound is known is not compared).
    fn eq(&self, o: &Self) -> bool {
        self.v == o.v
    }
}

impl std::fmt::Debug for IndexColumn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.v.fmt(f)
    }
}

impl From<Vec<u32>> for IndexColumn {
    fn from(v: Vec<u32>) -> IndexColumn {
        IndexColumn { v, bound: None }
    }
}

impl<'a> IntoIterator for &'a IndexColumn {
    type Item = &'a u32;
    type IntoIter = std::slice::Iter<'a, u32>;
    fn into_iter(self) -> Self::IntoIter {
        self.v.iter()
    }
}

impl FromIterator<u32> for IndexColumn {
    fn from_iter<I: IntoIterator<Item = u32>>(it: I) -> IndexColumn {
        IndexColumn::from(it.into_iter().collect::<Vec<u32>>())
    }
}

impl Serialize for IndexColumn {
    /// As a plain list of u32 (the layout of `Vec<u32>`).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.v.serialize(s)
    }
}

impl<'de> Deserialize<'de> for IndexColumn {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<IndexColumn, D::Error> {
        Ok(Vec::<u32>::deserialize(d)?.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_aligned_padded_with_zeros_and_serialise_as_lists() {
        let mut c: Column = (0..11).map(|k| k as f64 + 0.5).collect();
        assert_eq!(c.len(), 11);
        assert_eq!(c.padded().len(), 16);
        assert_eq!(c.as_ptr() as usize % 64, 0);
        assert!(c.padded()[11..].iter().all(|&x| x == 0.0));
        c.resize(9, 0.0);
        assert_eq!(c.padded().len(), 16);
        assert!(c.padded()[9..].iter().all(|&x| x == 0.0));
        let v: Vec<f64> = c.to_vec();
        assert_eq!(
            postcard::to_allocvec(&c).unwrap(),
            postcard::to_allocvec(&v).unwrap()
        );
        let back: Column = postcard::from_bytes(&postcard::to_allocvec(&v).unwrap()).unwrap();
        assert_eq!(back, c);
        let vs = vec![Vec3::new(1.0, 2.0, 3.0), Vec3::new(-1.0, 0.0, 1e-300)];
        let col: Vec3Column = vs.clone().into();
        assert_eq!(
            postcard::to_allocvec(&col).unwrap(),
            postcard::to_allocvec(&vs).unwrap()
        );
        assert_eq!(col.to_vec(), vs);
    }

    #[test]
    fn an_index_column_forgets_its_bound_when_it_changes() {
        let mut c = IndexColumn::from(vec![3, 1, 2]);
        assert!(c.all_below(4) && !c.all_below(3));
        c[0] = 7;
        assert!(!c.all_below(4) && c.all_below(8));
        let mut other = vec![0, 9];
        c.swap_vec(&mut other);
        assert!(!c.all_below(8) && c.all_below(10));
        assert_eq!(other, vec![7, 1, 2]);
        let mut empty = IndexColumn::default();
        assert!(empty.all_below(0));
        let bytes = postcard::to_allocvec(&c).unwrap();
        assert_eq!(bytes, postcard::to_allocvec(&vec![0u32, 9]).unwrap());
        assert_eq!(postcard::from_bytes::<IndexColumn>(&bytes).unwrap(), c);
    }
}
