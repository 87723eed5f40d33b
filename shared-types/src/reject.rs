//! Rejection reasons as enums whose codes and names are derived.
//!
//! A service declares its reasons once with [`reject_reasons!`](crate::reject_reasons):
//! the variant order gives the code (the index in [`Health::rejected`](crate::Health)),
//! the variant name gives the report name (`ImuOutOfOrder` -> `imu_out_of_order`).
//! There is no hand-kept name table to fall out of step. [`Counters`]
//! counts by reason and prints `name=count`.
//!
//! ```
//! shared_types::reject_reasons! {
//!     /// Why a sample was not used.
//!     pub enum Reason {
//!         /// A non-finite value.
//!         NonFinite,
//!         /// Older than the previous sample.
//!         OutOfOrder,
//!     }
//! }
//! use shared_types::reject::{Counters, RejectCode};
//! assert_eq!(Reason::OutOfOrder.code(), 1);
//! assert_eq!(Reason::OutOfOrder.name(), "out_of_order");
//! assert_eq!(Reason::from_code(0), Some(Reason::NonFinite));
//! let mut c = Counters::<Reason>::default();
//! c.count(Reason::OutOfOrder);
//! assert_eq!(c.to_string(), "out_of_order=1");
//! ```

use crate::MAX_REJECT_REASONS;
use core::fmt;
use core::marker::PhantomData;

/// A service's rejection reasons (implemented by [`reject_reasons!`](crate::reject_reasons)).
pub trait RejectCode: Copy + Eq + fmt::Debug + 'static {
    /// Every reason, in code order (at most [`MAX_REJECT_REASONS`]).
    const ALL: &'static [Self];

    /// The reason's code: its index in [`Self::ALL`] and in `Health::rejected`.
    fn code(self) -> usize;

    /// The reason's snake_case name, derived from the variant name.
    fn name(self) -> &'static str;

    /// The reason of a code, `None` beyond the last.
    fn from_code(code: usize) -> Option<Self> {
        Self::ALL.get(code).copied()
    }

    /// The name of a code as reported in `Health::rejected` (`"code_N"`
    /// beyond the last reason, which no service reports).
    fn name_of_code(code: usize) -> Option<&'static str> {
        Self::from_code(code).map(Self::name)
    }
}

/// Longest derived name, bytes.
pub const MAX_NAME_LEN: usize = 48;

/// A snake_case name built at compile time from a CamelCase identifier.
#[derive(Debug, Clone, Copy)]
pub struct SnakeName {
    buf: [u8; MAX_NAME_LEN],
    len: usize,
}

impl SnakeName {
    /// `CamelCase` -> `camel_case` (an underscore before every capital but
    /// the first). An identifier longer than [`MAX_NAME_LEN`] is a compile
    /// error where the table is built.
    pub const fn of(camel: &str) -> Self {
        let b = camel.as_bytes();
        let mut buf = [0u8; MAX_NAME_LEN];
        let (mut i, mut len) = (0, 0);
        while i < b.len() {
            let c = b[i];
            if c.is_ascii_uppercase() {
                if i > 0 {
                    buf[len] = b'_';
                    len += 1;
                }
                buf[len] = c.to_ascii_lowercase();
            } else {
                buf[len] = c;
            }
            len += 1;
            i += 1;
        }
        Self { buf, len }
    }

    /// The name.
    pub const fn as_str(&self) -> &str {
        match core::str::from_utf8(self.buf.split_at(self.len).0) {
            Ok(s) => s,
            Err(_) => panic!("identifiers are ASCII"),
        }
    }
}

/// Declares a rejection-reason enum: `#[repr(u8)]`, codes in declaration
/// order, names derived from the variants, [`RejectCode`], `Display` (the
/// name), `From<Reason> for usize` (the code),
/// and inherent `COUNT`, `ALL`, `code()`, `name()` and `from_code()`. A
/// compile-time check keeps the count within [`MAX_REJECT_REASONS`].
#[macro_export]
macro_rules! reject_reasons {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u8)]
        $vis enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every reason, in code order.
            pub const ALL: [$name; [$(stringify!($variant)),+].len()] = [$($name::$variant),+];
            /// Number of reasons (codes are `0..COUNT`).
            pub const COUNT: usize = Self::ALL.len();

            /// The reason's code (its index in `Health::rejected`).
            #[inline]
            pub const fn code(self) -> usize {
                self as usize
            }

            /// The reason's snake_case name (derived from the variant).
            pub fn name(self) -> &'static str {
                static NAMES: [$crate::reject::SnakeName; $name::COUNT] =
                    [$($crate::reject::SnakeName::of(stringify!($variant))),+];
                NAMES[self as usize].as_str()
            }

            /// The reason of a code, `None` beyond the last.
            pub fn from_code(code: usize) -> ::core::option::Option<Self> {
                Self::ALL.get(code).copied()
            }
        }

        impl $crate::reject::RejectCode for $name {
            const ALL: &'static [Self] = &$name::ALL;
            #[inline]
            fn code(self) -> usize {
                $name::code(self)
            }
            fn name(self) -> &'static str {
                $name::name(self)
            }
        }

        impl ::core::convert::From<$name> for usize {
            #[inline]
            fn from(r: $name) -> usize {
                r.code()
            }
        }

        impl ::core::fmt::Display for $name {
            fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                f.write_str(self.name())
            }
        }

        const _: () = assert!($name::COUNT <= $crate::MAX_REJECT_REASONS);
    };
}

/// Rejections counted by reason, laid out as `Health::rejected`.
pub struct Counters<R> {
    counts: [u64; MAX_REJECT_REASONS],
    reason: PhantomData<R>,
}

impl<R: RejectCode> Counters<R> {
    /// Counts one rejection.
    #[inline]
    pub fn count(&mut self, reason: R) {
        self.counts[reason.code()] += 1;
    }

    /// Counts `n` rejections.
    #[inline]
    pub fn add(&mut self, reason: R, n: u64) {
        self.counts[reason.code()] += n;
    }

    /// Rejections for `reason`.
    pub fn get(&self, reason: R) -> u64 {
        self.counts[reason.code()]
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The counts by code, one per reason (as a node hands them to
    /// `Health::take_counts`).
    pub fn counts(&self) -> &[u64] {
        &self.counts[..R::ALL.len()]
    }

    /// The sum of two sets of counts, reason by reason.
    pub fn plus(&self, other: &Self) -> Self {
        let mut counts = self.counts;
        for (c, o) in counts.iter_mut().zip(other.counts) {
            *c += o;
        }
        Self::from_health_array(counts)
    }

    /// The counts as `Health::rejected` (by code, the unused tail zero).
    pub fn health_array(&self) -> [u64; MAX_REJECT_REASONS] {
        self.counts
    }

    /// Counts read back from a `Health::rejected` of the service whose
    /// reasons `R` are.
    pub fn from_health_array(counts: [u64; MAX_REJECT_REASONS]) -> Self {
        Self {
            counts,
            reason: PhantomData,
        }
    }
}

impl<R> Default for Counters<R> {
    fn default() -> Self {
        Self {
            counts: [0; MAX_REJECT_REASONS],
            reason: PhantomData,
        }
    }
}

impl<R> Clone for Counters<R> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<R> Copy for Counters<R> {}

impl<R> PartialEq for Counters<R> {
    fn eq(&self, other: &Self) -> bool {
        self.counts == other.counts
    }
}

impl<R> Eq for Counters<R> {}

impl<R> fmt::Debug for Counters<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Counters")
            .field("counts", &self.counts)
            .finish()
    }
}

impl<R: RejectCode> fmt::Display for Counters<R> {
    /// `name=count` for every reason with a non-zero count, comma separated
    /// (`none` when there is none); a count under a code beyond the last
    /// reason shows as `code_N=count`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut any = false;
        for (code, &n) in self.counts.iter().enumerate() {
            if n == 0 {
                continue;
            }
            if any {
                f.write_str(", ")?;
            }
            match R::name_of_code(code) {
                Some(name) => write!(f, "{name}={n}")?,
                None => write!(f, "code_{code}={n}")?,
            }
            any = true;
        }
        if !any {
            f.write_str("none")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::string::ToString;

    crate::reject_reasons! {
        /// Test reasons.
        enum Why {
            /// First.
            NonFinite,
            /// Second.
            UdpNotAllowed,
            /// Third.
            X,
        }
    }

    #[test]
    fn codes_follow_the_order_and_names_the_variants() {
        assert_eq!(Why::COUNT, 3);
        for (i, r) in Why::ALL.iter().enumerate() {
            assert_eq!(r.code(), i);
            assert_eq!(Why::from_code(i), Some(*r));
        }
        assert_eq!(Why::from_code(3), None);
        let names = Why::ALL.map(Why::name);
        assert_eq!(names, ["non_finite", "udp_not_allowed", "x"]);
        assert_eq!(usize::from(Why::X), 2);
    }

    #[test]
    fn counters_print_names_and_unknown_codes() {
        let mut c = Counters::<Why>::default();
        assert_eq!(c.to_string(), "none");
        c.count(Why::UdpNotAllowed);
        c.count(Why::UdpNotAllowed);
        c.count(Why::NonFinite);
        assert_eq!((c.get(Why::UdpNotAllowed), c.total()), (2, 3));
        assert_eq!(c.counts(), [1, 2, 0]);
        let mut d = Counters::<Why>::default();
        d.add(Why::X, 5);
        assert_eq!(c.plus(&d).counts(), [1, 2, 5]);
        let mut raw = c.health_array();
        raw[9] = 4;
        let c = Counters::<Why>::from_health_array(raw);
        assert_eq!(c.to_string(), "non_finite=1, udp_not_allowed=2, code_9=4");
    }
}
