-- 0005_tokens: named API tokens with roles (server/core/role.hpp, docs/server.md "Roles and
-- tokens"), made and revoked by `agv-station token add|revoke`. Only the SHA-256 of a token is
-- kept (lower-case hex), never the token itself. A revoked token keeps its row, so that its name,
-- recorded with the operator actions it made, is never given to another token.

CREATE TABLE tokens (
  name          TEXT PRIMARY KEY NOT NULL
                CHECK (length(name) BETWEEN 1 AND 64 AND name NOT GLOB '*[^A-Za-z0-9._-]*'),
  role          TEXT NOT NULL CHECK (role IN ('viewer', 'operator', 'admin')),
  hash          TEXT NOT NULL UNIQUE CHECK (length(hash) = 64 AND hash NOT GLOB '*[^0-9a-f]*'),
  created_at_ms INTEGER NOT NULL,
  revoked_at_ms INTEGER  -- NULL while the token is valid
) WITHOUT ROWID;
