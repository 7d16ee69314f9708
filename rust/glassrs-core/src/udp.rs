//! Live UDP reception with a bounded queue that counts what it drops.
