"""The console's credential: how strong a given one must be, and a generated one.

The rule (docs/deployment.md): a credential travels in a URL (``?token=``), so it is made of the
URL-safe characters ``A-Z a-z 0-9 - _`` only, and it must carry at least ``MIN_BITS`` (128)
bits if its characters were drawn at random: 32 or more characters when they are all hex digits
(4 bits each), 22 or more otherwise (6 bits each, the URL-safe base64 alphabet). A length is all
that can be checked: a long credential that is not random (a word repeated) passes the rule and
is still weak. :func:`new_credential` draws one of 32 characters (192 bits).
"""

from __future__ import annotations

import math
import secrets
import string

MIN_BITS = 128  # the least a credential may carry [bits]
HEX_DIGITS = frozenset(string.hexdigits)
URL_SAFE = frozenset(string.ascii_letters + string.digits + "-_")
HEX_BITS = 4.0  # per hex digit
URL_SAFE_BITS = math.log2(len(URL_SAFE))  # 6 per character of the URL-safe base64 alphabet
MIN_HEX_LENGTH = math.ceil(MIN_BITS / HEX_BITS)  # 32
MIN_URL_SAFE_LENGTH = math.ceil(MIN_BITS / URL_SAFE_BITS)  # 22
GENERATED_BYTES = 24  # a generated credential's randomness [bytes]: 32 characters, 192 bits


def credential_bits(credential: str) -> float:
    """The bits ``credential`` carries if its characters were drawn at random from the smallest
    of the two alphabets (hex digits, URL-safe base64) that holds them all [bits]."""
    per_char = HEX_BITS if set(credential) <= HEX_DIGITS else URL_SAFE_BITS
    return len(credential) * per_char


def check_credential(credential: str) -> None:
    """Refuses a credential that breaks the rule (the module's docstring).

    Raises:
        ValueError: a character outside ``A-Z a-z 0-9 - _``, or fewer than 128 bits; the message
            names the bound.
    """
    bad = sorted(set(credential) - URL_SAFE)
    if bad:
        shown = "".join(bad[:5])
        raise ValueError(
            f"the console credential holds characters outside A-Z a-z 0-9 - _ ({shown!r}): it "
            "travels in a URL"
        )
    bits = credential_bits(credential)
    if bits < MIN_BITS:
        raise ValueError(
            f"the console credential carries {bits:.0f} bits, at least {MIN_BITS} are needed: "
            f"{MIN_URL_SAFE_LENGTH} or more characters of A-Z a-z 0-9 - _ (or {MIN_HEX_LENGTH} "
            "or more hex digits), drawn at random, e.g. python3 -c 'import secrets; "
            "print(secrets.token_urlsafe(24))'"
        )


def new_credential() -> str:
    """A random credential of 32 URL-safe characters (192 bits)."""
    return secrets.token_urlsafe(GENERATED_BYTES)
