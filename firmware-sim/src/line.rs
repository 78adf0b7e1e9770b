//! A fixed-size line buffer: collects formatted text and hands it to a sink one line at a time.
//!
//! Each semihosting write traps into the debugger (here QEMU), and `core::fmt` writes a line in
//! many small pieces; buffering a line makes one call per line.

use core::fmt;

/// Capacity of a [`LineBuffer`] in bytes; longer lines are handed over in pieces of this size.
pub const LINE_CAPACITY: usize = 192;

/// Buffers text until a newline (or [`LINE_CAPACITY`] bytes), then calls `sink` with it.
pub struct LineBuffer<F: FnMut(&[u8])> {
    buf: [u8; LINE_CAPACITY],
    len: usize,
    sink: F,
}

impl<F: FnMut(&[u8])> LineBuffer<F> {
    /// An empty buffer that flushes into `sink`.
    pub fn new(sink: F) -> Self {
        LineBuffer {
            buf: [0; LINE_CAPACITY],
            len: 0,
            sink,
        }
    }

    /// Hands any buffered text to the sink.
    pub fn flush(&mut self) {
        if let Some(text) = self.buf.get(..self.len) {
            if !text.is_empty() {
                (self.sink)(text);
            }
        }
        self.len = 0;
    }
}

impl<F: FnMut(&[u8])> fmt::Write for LineBuffer<F> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for &byte in s.as_bytes() {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = byte;
                self.len += 1;
            }
            if byte == b'\n' || self.len == LINE_CAPACITY {
                self.flush();
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::fmt::Write;

    #[test]
    fn hands_over_whole_lines_and_splits_long_ones() {
        let mut pieces: std::vec::Vec<std::vec::Vec<u8>> = std::vec::Vec::new();
        {
            let mut lb = LineBuffer::new(|b: &[u8]| pieces.push(b.to_vec()));
            write!(lb, "a{}b\nc", 1).unwrap();
            let long = [b'x'; LINE_CAPACITY + 3];
            lb.write_str(core::str::from_utf8(&long).unwrap()).unwrap();
            lb.flush();
        }
        assert_eq!(pieces[0], b"a1b\n");
        assert_eq!(pieces[1].len(), LINE_CAPACITY);
        assert_eq!(pieces[1][0], b'c');
        assert_eq!(pieces[2], b"xxxx");
        assert_eq!(pieces.len(), 3);
    }
}
