//! Printing a command's output so that a reader that stops early (`crowdnav compare DIR |
//! head`) ends the output, not the program: a closed pipe is a normal end, where `println!`
//! would panic.

use std::io::{ErrorKind, Write};

/// Writes `text` to `out` and flushes it; a closed pipe ([`ErrorKind::BrokenPipe`]) counts
/// as done.
pub fn write_text(out: &mut impl Write, text: &str) -> std::io::Result<()> {
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == ErrorKind::BrokenPipe => Ok(()),
        other => other,
    }
}

/// [`write_text`] to the locked standard output.
pub fn print(text: &str) -> std::io::Result<()> {
    write_text(&mut std::io::stdout().lock(), text)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Takes `room` bytes, then fails with `kind`.
    struct Closing {
        room: usize,
        kind: ErrorKind,
        taken: Vec<u8>,
    }

    impl Write for Closing {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room == 0 {
                return Err(self.kind.into());
            }
            let n = buf.len().min(self.room);
            self.room -= n;
            self.taken.extend_from_slice(&buf[..n]);
            Ok(n)
        }

        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_closed_pipe_ends_the_output_and_other_errors_stay() {
        let mut pipe = Closing {
            room: 4,
            kind: ErrorKind::BrokenPipe,
            taken: Vec::new(),
        };
        assert!(write_text(&mut pipe, "line one\nline two\n").is_ok());
        assert_eq!(pipe.taken, b"line");
        let mut full = Closing {
            room: 0,
            kind: ErrorKind::Other,
            taken: Vec::new(),
        };
        let e = write_text(&mut full, "x").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Other);
    }
}
