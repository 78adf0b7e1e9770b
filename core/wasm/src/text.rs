//! Error messages without `core::fmt`: its formatting machinery alone would take a sizeable part
//! of the 64 KiB size budget, and messages here only join text and integers.

use alloc::string::String;

/// A value that can be appended to a message.
pub trait Piece {
    /// Appends `self` to `out`.
    fn push_to(&self, out: &mut String);
}

impl Piece for &str {
    fn push_to(&self, out: &mut String) {
        out.push_str(self);
    }
}

impl Piece for String {
    fn push_to(&self, out: &mut String) {
        out.push_str(self);
    }
}

/// Appends the decimal digits of `v`.
fn push_u64(mut v: u64, out: &mut String) {
    let mut digits = [0u8; 20];
    let mut n = 0;
    loop {
        if let Some(d) = digits.get_mut(n) {
            *d = b'0' + (v % 10) as u8;
        }
        n += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    for d in digits.iter().take(n).rev() {
        out.push(char::from(*d));
    }
}

macro_rules! unsigned_piece {
    ($($t:ty),*) => {$(
        impl Piece for $t {
            fn push_to(&self, out: &mut String) {
                push_u64(u64::from(*self), out);
            }
        }
    )*};
}
unsigned_piece!(u8, u16, u32, u64);

impl Piece for usize {
    fn push_to(&self, out: &mut String) {
        push_u64(*self as u64, out);
    }
}

impl Piece for i32 {
    fn push_to(&self, out: &mut String) {
        if *self < 0 {
            out.push('-');
        }
        push_u64(u64::from(self.unsigned_abs()), out);
    }
}

/// Joins pieces (`&str`, `String`, unsigned integers, `i32`) into a `String`:
/// `msg!["k = ", k, " is too large"]`.
#[macro_export]
macro_rules! msg {
    ($($piece:expr),* $(,)?) => {{
        let mut out = alloc::string::String::new();
        $($crate::text::Piece::push_to(&$piece, &mut out);)*
        out
    }};
}

#[cfg(test)]
mod tests {
    #[test]
    fn joins_text_and_integers() {
        let s: &str = "x";
        assert_eq!(
            msg![
                s,
                " = ",
                0u32,
                ", ",
                1234567usize,
                ", ",
                -42i32,
                ", ",
                u64::MAX
            ],
            "x = 0, 1234567, -42, 18446744073709551615"
        );
    }
}
