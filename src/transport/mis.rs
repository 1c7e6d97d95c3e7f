//! MIS weight functions over the strategies of one path.
