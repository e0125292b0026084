"""Raw CDR codec for the tick path: joint states in, commands out, without message objects
(:mod:`.decode`, :mod:`.encode`, the shared wire format :mod:`.wire`)."""
