//! A fixed-capacity FIFO queue that never allocates: the newest `N` items
//! in arrival order, the oldest dropped when a new one finds it full.
//!
//! ```
//! use shared_types::queue::BoundedQueue;
//! let mut q = BoundedQueue::<u32, 2>::new();
//! assert!(q.push(1) && q.push(2));
//! assert!(!q.push(3)); // full: 1 went
//! assert_eq!(q.as_slice(), [2, 3]);
//! assert_eq!(q.pop_front_if(|&x| x < 3), Some(2));
//! assert_eq!(q.pop_front_if(|&x| x < 3), None);
//! ```

/// Up to `N` items, oldest first; see the module doc.
#[derive(Debug, Clone)]
pub struct BoundedQueue<T, const N: usize> {
    items: [T; N],
    len: usize,
}

impl<T: Copy + Default, const N: usize> BoundedQueue<T, N> {
    /// An empty queue.
    pub fn new() -> Self {
        Self {
            items: [T::default(); N],
            len: 0,
        }
    }

    /// Queues `item` at the back; `false` when the oldest item had to go
    /// to make room for it.
    pub fn push(&mut self, item: T) -> bool {
        let kept = self.len < N;
        if !kept {
            self.items.copy_within(1.., 0);
            self.len -= 1;
        }
        self.items[self.len] = item;
        self.len += 1;
        kept
    }

    /// Removes and returns the oldest item if `ready` accepts it.
    pub fn pop_front_if(&mut self, ready: impl FnOnce(&T) -> bool) -> Option<T> {
        let first = *self.as_slice().first()?;
        if !ready(&first) {
            return None;
        }
        self.items.copy_within(1..self.len, 0);
        self.len -= 1;
        Some(first)
    }

    /// Hands every item `take` accepts to `f`, oldest first, and removes
    /// it; the others stay, in their order.
    pub fn take_where(&mut self, take: impl Fn(&T) -> bool, mut f: impl FnMut(T)) {
        let mut kept = 0;
        for i in 0..self.len {
            let item = self.items[i];
            if take(&item) {
                f(item);
            } else {
                self.items[kept] = item;
                kept += 1;
            }
        }
        self.len = kept;
    }

    /// Removes every item.
    pub fn clear(&mut self) {
        self.len = 0;
    }
}

impl<T, const N: usize> BoundedQueue<T, N> {
    /// The capacity, `N`.
    pub const CAPACITY: usize = N;

    /// The items, oldest first.
    pub fn as_slice(&self) -> &[T] {
        &self.items[..self.len]
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` without items.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl<T: Copy + Default, const N: usize> Default for BoundedQueue<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_queue_drops_its_oldest() {
        let mut q = BoundedQueue::<u8, 3>::new();
        assert!(q.is_empty());
        for i in 0..3 {
            assert!(q.push(i));
        }
        assert!(!q.push(3));
        assert!(!q.push(4));
        assert_eq!(q.as_slice(), [2, 3, 4]);
        assert_eq!(q.len(), BoundedQueue::<u8, 3>::CAPACITY);
        q.clear();
        assert!(q.is_empty());
        assert_eq!(q.pop_front_if(|_| true), None);
    }

    #[test]
    fn pop_front_if_stops_at_the_first_refused() {
        let mut q = BoundedQueue::<u8, 4>::new();
        for i in [1, 5, 2] {
            q.push(i);
        }
        assert_eq!(q.pop_front_if(|&x| x < 3), Some(1));
        // 2 is ready but behind 5: order is kept
        assert_eq!(q.pop_front_if(|&x| x < 3), None);
        assert_eq!(q.as_slice(), [5, 2]);
    }

    #[test]
    fn take_where_keeps_the_rest_in_order() {
        let mut q = BoundedQueue::<u8, 5>::new();
        for i in [4, 1, 6, 2, 7] {
            q.push(i);
        }
        let mut taken = [0u8; 5];
        let mut n = 0;
        q.take_where(
            |&x| x < 5,
            |x| {
                taken[n] = x;
                n += 1;
            },
        );
        assert_eq!(&taken[..n], [4, 1, 2]);
        assert_eq!(q.as_slice(), [6, 7]);
    }
}
