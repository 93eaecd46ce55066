//! Thread-local settings that hold for the duration of one call: a file reader's layout
//! version ([`crate::format::reading`]), the contact options of a validation run
//! ([`crate::protocol::validate::with_contact`]).

use std::cell::Cell;
use std::thread::LocalKey;

/// Runs `f` with the thread-local `key` set to `value`, then puts back what it held before,
/// also when `f` panics (a caught panic must not leave the setting behind for the next call
/// on this thread).
pub fn with<T: Copy + 'static, R>(
    key: &'static LocalKey<Cell<T>>,
    value: T,
    f: impl FnOnce() -> R,
) -> R {
    struct Restore<T: Copy + 'static>(&'static LocalKey<Cell<T>>, T);
    impl<T: Copy + 'static> Drop for Restore<T> {
        fn drop(&mut self) {
            self.0.with(|c| c.set(self.1));
        }
    }
    let _restore = Restore(key, key.with(|c| c.replace(value)));
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        static SETTING: Cell<u32> = const { Cell::new(1) };
    }

    #[test]
    fn the_setting_holds_inside_and_is_put_back_after_a_panic() {
        assert_eq!(with(&SETTING, 2, || SETTING.with(Cell::get)), 2);
        assert_eq!(SETTING.with(Cell::get), 1);
        let caught = std::panic::catch_unwind(|| with(&SETTING, 3, || panic!("inside")));
        assert!(caught.is_err());
        assert_eq!(SETTING.with(Cell::get), 1);
    }
}
