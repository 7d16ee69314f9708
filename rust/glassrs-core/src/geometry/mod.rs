//! Geometry shared by the methods: line and plane fits, neighbourhoods on the ring × column layout,
//! grid traversal.
