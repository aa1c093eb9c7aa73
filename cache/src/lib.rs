//! Content-addressed result store (see issue 4). Empty until the cache lands.
