# The controller's answer to a LeaseRequest query (omnisurf/<robot>/cmd/lease).

bool accepted
# Why not, when refused (e.g. held by another console); empty otherwise.
string reason
# The console holding the lease after this request; empty when nobody holds it.
string holder
