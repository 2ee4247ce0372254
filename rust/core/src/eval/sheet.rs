//! Contact sheets: each meta-handle of a shape at three values (L, 0, R), shaded renders in a
//! grid, so a person can see and name what each handle does.
