//! The AAU-BOT1 filter of Section 8.3.
