//! Binary descriptor types and their bit order.
//!
//! # Bit order
//! Bit `i` of a descriptor is the sign of output unit `i` of the network (`1` when the unit's
//! pre-activation is `> 0`, Eq. 8 of the paper). In an integer code (`u16`, `u32`, `u64`) bit `i`
//! is `(code >> i) & 1`, so output 0 is the least significant bit. In a wide code `[u64; N]`, bit
//! `i` lives in word `i / 64` at position `i % 64`. Serialised codes ([`Code::write_le`]) are
//! little-endian, so in every width byte `k`, bit `j` (LSB = 0) is output unit `8k + j`: the byte
//! stream of a 64-bit code is the same whether it is stored as one `u64` or as two `u32` halves.

use crate::error::{Error, Result};

mod sealed {
    pub trait Sealed {}
    impl Sealed for u16 {}
    impl Sealed for u32 {}
    impl Sealed for u64 {}
    impl<const N: usize> Sealed for [u64; N] {}
}

/// A fixed-width binary descriptor: `u16`, `u32`, `u64` (16, 32, 64 bits) or `[u64; N]`
/// (`64·N` bits; models support N = 2, 3, 4 — 128, 192 and 256 bits).
///
/// Sealed: the matching code relies on each width's popcount path.
pub trait Code: Copy + Eq + core::fmt::Debug + sealed::Sealed {
    /// Number of bits, `r`.
    const BITS: usize;
    /// Serialised size in bytes, `r / 8`.
    const BYTES: usize = Self::BITS / 8;
    /// The all-zero code.
    const ZERO: Self;

    /// Hamming distance: the number of bits in which `self` and `other` differ (XOR + popcount).
    fn distance(&self, other: &Self) -> u32;
    /// Number of set bits.
    fn ones(&self) -> u32;
    /// Bit `i` (see the module docs for the order); `false` when `i >= BITS`.
    fn bit(&self, i: usize) -> bool;
    /// `self` with bit `i` set; unchanged when `i >= BITS`.
    #[must_use]
    fn with_bit(self, i: usize) -> Self;

    /// Writes the code as [`Self::BYTES`] little-endian bytes at the start of `out`.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] when `out` is shorter than [`Self::BYTES`].
    fn write_le(&self, out: &mut [u8]) -> Result<()> {
        let capacity = out.len();
        let dst = out.get_mut(..Self::BYTES).ok_or(Error::CapacityExceeded {
            capacity,
            needed: Self::BYTES,
        })?;
        dst.fill(0);
        for i in 0..Self::BITS {
            if self.bit(i) {
                if let Some(b) = dst.get_mut(i / 8) {
                    *b |= 1 << (i % 8);
                }
            }
        }
        Ok(())
    }

    /// Reads a code from the first [`Self::BYTES`] bytes of `bytes` (little-endian).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `bytes` is shorter than [`Self::BYTES`].
    fn read_le(bytes: &[u8]) -> Result<Self> {
        let src = bytes.get(..Self::BYTES).ok_or(Error::DimensionMismatch {
            expected: Self::BYTES,
            found: bytes.len(),
        })?;
        let mut code = Self::ZERO;
        for (k, byte) in src.iter().enumerate() {
            for j in 0..8 {
                if byte & (1 << j) != 0 {
                    code = code.with_bit(8 * k + j);
                }
            }
        }
        Ok(code)
    }
}

macro_rules! int_code {
    ($t:ty) => {
        impl Code for $t {
            const BITS: usize = <$t>::BITS as usize;
            const ZERO: Self = 0;
            #[inline(always)]
            fn distance(&self, other: &Self) -> u32 {
                (self ^ other).count_ones()
            }
            #[inline(always)]
            fn ones(&self) -> u32 {
                self.count_ones()
            }
            #[inline(always)]
            fn bit(&self, i: usize) -> bool {
                i < <Self as Code>::BITS && (self >> i) & 1 == 1
            }
            #[inline(always)]
            fn with_bit(self, i: usize) -> Self {
                if i < <Self as Code>::BITS {
                    self | (1 << i)
                } else {
                    self
                }
            }
            fn write_le(&self, out: &mut [u8]) -> Result<()> {
                let capacity = out.len();
                let dst = out
                    .get_mut(..<Self as Code>::BYTES)
                    .ok_or(Error::CapacityExceeded {
                        capacity,
                        needed: <Self as Code>::BYTES,
                    })?;
                dst.copy_from_slice(&self.to_le_bytes());
                Ok(())
            }
            fn read_le(bytes: &[u8]) -> Result<Self> {
                let mut a = [0u8; <$t>::BITS as usize / 8];
                let src = bytes.get(..a.len()).ok_or(Error::DimensionMismatch {
                    expected: <Self as Code>::BYTES,
                    found: bytes.len(),
                })?;
                a.copy_from_slice(src);
                Ok(<$t>::from_le_bytes(a))
            }
        }
    };
}

int_code!(u16);
int_code!(u32);
int_code!(u64);

impl<const N: usize> Code for [u64; N] {
    const BITS: usize = 64 * N;
    const ZERO: Self = [0; N];
    #[inline(always)]
    fn distance(&self, other: &Self) -> u32 {
        self.iter()
            .zip(other.iter())
            .map(|(a, b)| (a ^ b).count_ones())
            .sum()
    }
    #[inline(always)]
    fn ones(&self) -> u32 {
        self.iter().map(|w| w.count_ones()).sum()
    }
    #[inline(always)]
    fn bit(&self, i: usize) -> bool {
        self.get(i / 64).is_some_and(|w| (w >> (i % 64)) & 1 == 1)
    }
    #[inline(always)]
    fn with_bit(mut self, i: usize) -> Self {
        if let Some(w) = self.get_mut(i / 64) {
            *w |= 1 << (i % 64);
        }
        self
    }
    fn write_le(&self, out: &mut [u8]) -> Result<()> {
        let capacity = out.len();
        let dst = out.get_mut(..Self::BYTES).ok_or(Error::CapacityExceeded {
            capacity,
            needed: Self::BYTES,
        })?;
        for (chunk, w) in dst.chunks_exact_mut(8).zip(self.iter()) {
            chunk.copy_from_slice(&w.to_le_bytes());
        }
        Ok(())
    }
    fn read_le(bytes: &[u8]) -> Result<Self> {
        let src = bytes.get(..Self::BYTES).ok_or(Error::DimensionMismatch {
            expected: Self::BYTES,
            found: bytes.len(),
        })?;
        let mut code = [0u64; N];
        for (w, chunk) in code.iter_mut().zip(src.chunks_exact(8)) {
            let mut a = [0u8; 8];
            a.copy_from_slice(chunk);
            *w = u64::from_le_bytes(a);
        }
        Ok(code)
    }
}

/// Writes `codes` back to back as little-endian bytes (`codes.len() · C::BYTES` bytes) into `out`
/// and returns the used prefix.
///
/// # Errors
/// [`Error::CapacityExceeded`] when `out` is too short; `out` is then left unchanged.
pub fn write_codes<'o, C: Code>(codes: &[C], out: &'o mut [u8]) -> Result<&'o mut [u8]> {
    let needed = codes
        .len()
        .checked_mul(C::BYTES)
        .ok_or(Error::CapacityExceeded {
            capacity: out.len(),
            needed: usize::MAX,
        })?;
    let capacity = out.len();
    let used = out
        .get_mut(..needed)
        .ok_or(Error::CapacityExceeded { capacity, needed })?;
    for (chunk, code) in used.chunks_exact_mut(C::BYTES).zip(codes) {
        code.write_le(chunk)?;
    }
    Ok(used)
}

/// Reads back-to-back little-endian codes from `bytes` into `out`; returns how many were read
/// (`bytes.len() / C::BYTES`).
///
/// # Errors
/// [`Error::DimensionMismatch`] when `bytes.len()` is not a multiple of `C::BYTES`;
/// [`Error::CapacityExceeded`] when `out` holds fewer codes than `bytes` does.
pub fn read_codes<C: Code>(bytes: &[u8], out: &mut [C]) -> Result<usize> {
    if !bytes.len().is_multiple_of(C::BYTES) {
        return Err(Error::DimensionMismatch {
            expected: (bytes.len() / C::BYTES + 1) * C::BYTES,
            found: bytes.len(),
        });
    }
    let n = bytes.len() / C::BYTES;
    let capacity = out.len();
    let dst = out.get_mut(..n).ok_or(Error::CapacityExceeded {
        capacity,
        needed: n,
    })?;
    for (code, chunk) in dst.iter_mut().zip(bytes.chunks_exact(C::BYTES)) {
        *code = C::read_le(chunk)?;
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bit_order_is_lsb_first_and_byte_stream_is_width_independent() {
        let c64 = 0u64.with_bit(0).with_bit(9).with_bit(63);
        assert_eq!(c64, 1 | (1 << 9) | (1 << 63));
        let mut b = [0u8; 8];
        c64.write_le(&mut b).unwrap();
        assert_eq!(b, [0x01, 0x02, 0, 0, 0, 0, 0, 0x80]);
        // The default (bit-by-bit) serialiser of the wide type agrees with the integer one.
        let w = [0u64; 2].with_bit(0).with_bit(9).with_bit(127);
        let mut wb = [0u8; 16];
        w.write_le(&mut wb).unwrap();
        assert_eq!(wb[..2], [0x01, 0x02]);
        assert_eq!(wb[15], 0x80);
        assert_eq!(<[u64; 2]>::read_le(&wb).unwrap(), w);
        assert_eq!(u64::read_le(&b).unwrap(), c64);
    }

    #[test]
    fn out_of_range_bits_are_ignored() {
        assert_eq!(0u16.with_bit(16), 0);
        assert!(!0xffffu16.bit(16));
        assert_eq!([0u64; 2].with_bit(128), [0, 0]);
        assert!(![u64::MAX; 2].bit(128));
    }

    #[test]
    fn short_buffers_are_errors() {
        assert!(matches!(
            7u32.write_le(&mut [0u8; 3]),
            Err(Error::CapacityExceeded {
                capacity: 3,
                needed: 4
            })
        ));
        assert!(matches!(
            u64::read_le(&[0u8; 7]),
            Err(Error::DimensionMismatch { .. })
        ));
        assert!(read_codes::<u32>(&[0u8; 9], &mut [0u32; 4]).is_err());
        assert!(read_codes::<u32>(&[0u8; 12], &mut [0u32; 2]).is_err());
    }

    #[test]
    fn codes_round_trip_through_bytes() {
        let codes = [0x1234u16, 0xfffe, 0];
        let mut buf = [0u8; 8];
        let used = write_codes(&codes, &mut buf).unwrap();
        assert_eq!(used, &[0x34, 0x12, 0xfe, 0xff, 0, 0]);
        let mut back = [0u16; 3];
        assert_eq!(read_codes(&buf[..6], &mut back).unwrap(), 3);
        assert_eq!(back, codes);
    }
}
