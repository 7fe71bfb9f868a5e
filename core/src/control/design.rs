//! Weight search for design families (Tables 5.1, 5.4): placeholder, filled below.
