# The controller's answer to a ParameterChange query (omnisurf/<robot>/cmd/params).

# True: every override was valid and the new parameters apply from the next control tick.
bool accepted
# Why not, naming the key, its value and what is allowed; empty when accepted.
string reason
