/* lflapdyn_batch.c -- the hot paths of the output layer (lua/flapdyn/output.lua):
 * number formatting, CSV/JSON rendering of result rows and SHA-256, so that
 * writing a result of 10^5..10^6 rows costs no per-cell Lua call.
 *
 *   core._fmtnum(x [, nonfinite])  -> shortest text that reads back as x
 *   core._render_rows(rows, ncol, "csv" | "json") -> text of the rows
 *   core._sha256(s) -> lowercase hex digest (FIPS 180-4, by GNU Nettle)
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <nettle/sha2.h>

#include "lflapdyn_aux.h"

/* ------------------------------------------------------------ numbers */

/* The fewest significant digits (1..17) that read back as exactly x; a
   float always carries '.', 'e', "inf" or "nan".  Returns the length. */
static int fmt_double(char *buf, size_t n, double x) {
  if (isnan(x)) return snprintf(buf, n, "nan");
  if (isinf(x)) return snprintf(buf, n, x > 0 ? "inf" : "-inf");
  /* the first of 15, 16, 17 digits that round-trips.  16 is tried first:
     if 15 digits round-trip so do 16, and if 16 fail so do 15 -- except at
     a power of two, whose rounding interval is narrower below, so there 15
     is tried as well.  Two conversions for almost every number. */
  if (x != 0 && fabs(x) < DBL_MIN) {
    /* a subnormal carries fewer bits, so fewer than 15 digits may do
       (5e-324): the first precision from 1 up that round-trips */
    int len = 0;
    for (int prec = 1; prec <= 17; prec++) {
      len = snprintf(buf, n, "%.*g", prec, x);
      if (strtod(buf, NULL) == x) break;
    }
    return len;
  }
  char b15[40];
  int len = snprintf(buf, n, "%.16g", x);
  int ok16 = strtod(buf, NULL) == x, e;
  if (ok16 || frexp(x, &e) == 0.5 || frexp(x, &e) == -0.5) {
    int l15 = snprintf(b15, sizeof b15, "%.15g", x);
    if (strtod(b15, NULL) == x && l15 < (int)n) {
      memcpy(buf, b15, (size_t)l15 + 1);
      len = l15;
      ok16 = 1;
    }
  }
  if (!ok16) len = snprintf(buf, n, "%.17g", x);
  if (strpbrk(buf, ".eE") == NULL && len + 2 < (int)n) {
    buf[len++] = '.';
    buf[len++] = '0';
    buf[len] = '\0';
  }
  return len;
}

/* Number at idx as text; nonfinite replaces nan/inf when not NULL. */
static int fmt_number(lua_State *L, int idx, char *buf, size_t n, const char *nonfinite) {
  if (lua_isinteger(L, idx)) return snprintf(buf, n, LUA_INTEGER_FMT, (LUAI_UACINT)lua_tointeger(L, idx));
  double x = (double)lua_tonumber(L, idx);
  if (nonfinite != NULL && !isfinite(x)) {
    int k = snprintf(buf, n, "%s", nonfinite); /* may truncate: never report more than buf holds */
    return k < (int)n ? k : (int)n - 1;
  }
  return fmt_double(buf, n, x);
}

static int l_fmtnum(lua_State *L) {
  luaL_checktype(L, 1, LUA_TNUMBER);
  const char *nonfinite = luaL_optstring(L, 2, NULL);
  if (nonfinite != NULL && !lua_isinteger(L, 1) && !isfinite(lua_tonumber(L, 1))) {
    lua_pushvalue(L, 2); /* the replacement text, whatever its length */
    return 1;
  }
  char buf[64];
  int len = fmt_number(L, 1, buf, sizeof buf, nonfinite);
  lua_pushlstring(L, buf, (size_t)len);
  return 1;
}

/* ------------------------------------------------------------ rows */

/* A string cell of the CSV dialect: always quoted, '"' doubled (RFC 4180),
   so that "1", "nan", "true" or "" read back as strings, not values. */
static void add_csv_string(luaL_Buffer *b, const char *s, size_t len) {
  luaL_addchar(b, '"');
  for (size_t i = 0; i < len; i++) {
    if (s[i] == '"') luaL_addchar(b, '"');
    luaL_addchar(b, s[i]);
  }
  luaL_addchar(b, '"');
}

static void add_json_string(luaL_Buffer *b, const char *s, size_t len) {
  luaL_addchar(b, '"');
  for (size_t i = 0; i < len; i++) {
    unsigned char c = (unsigned char)s[i];
    const char *esc = NULL;
    switch (c) {
      case '"': esc = "\\\""; break;
      case '\\': esc = "\\\\"; break;
      case '\b': esc = "\\b"; break;
      case '\f': esc = "\\f"; break;
      case '\n': esc = "\\n"; break;
      case '\r': esc = "\\r"; break;
      case '\t': esc = "\\t"; break;
      default: break;
    }
    if (esc != NULL) {
      luaL_addstring(b, esc);
    } else if (c < 32 || c == 127) {
      char u[8];
      snprintf(u, sizeof u, "\\u%04x", c);
      luaL_addstring(b, u);
    } else {
      luaL_addchar(b, (char)c);
    }
  }
  luaL_addchar(b, '"');
}

/* Most cells one call renders (callers go in chunks of rows). */
#define RENDER_MAXCELLS ((lua_Integer)1 << 22)

/* core._render_rows(rows, ncol, "csv" | "json" [, first [, last]]): rows
   first..last (default all) as CSV lines joined by "\n", or JSON lines
   "    [a, b, ...]" joined by ",\n" (no final newline).  Cells: numbers
   (shortest round trip), strings, booleans, nil (CSV empty, JSON null).
   Raw access only (no metamethods run); at most 2^22 cells per call. */
static int l_render_rows(lua_State *L) {
  static const char *const fmts[] = {"csv", "json", NULL};
  luaL_checktype(L, 1, LUA_TTABLE);
  lua_Integer ncol = luaL_checkinteger(L, 2);
  int json = luaL_checkoption(L, 3, NULL, fmts);
  luaL_argcheck(L, ncol >= 1 && ncol <= 100000, 2, "ncol must be in 1..100000");
  lua_Integer nrows = (lua_Integer)lua_rawlen(L, 1);
  lua_Integer first = luaL_optinteger(L, 4, 1);
  lua_Integer last = luaL_optinteger(L, 5, nrows);
  luaL_argcheck(L, first >= 1, 4, "first must be >= 1");
  luaL_argcheck(L, last <= nrows, 5, "last must be <= #rows");
  if (last >= first && (last - first + 1) > RENDER_MAXCELLS / ncol)
    return luaL_error(L, "bad argument (%I rows x %I columns is more than %I cells per call)",
                      (LUAI_UACINT)(last - first + 1), (LUAI_UACINT)ncol,
                      (LUAI_UACINT)RENDER_MAXCELLS);
  luaL_Buffer b;
  lua_settop(L, 3);
  luaL_buffinit(L, &b);
  for (lua_Integer i = first; i <= last; i++) {
    /* stack use between buffer operations stays balanced */
    if (lua_rawgeti(L, 1, i) != LUA_TTABLE) {
      return luaL_error(L, "rows[%I] is a %s, expected a table", (LUAI_UACINT)i, luaL_typename(L, -1));
    }
    lua_pop(L, 1);
    if (i > first) luaL_addstring(&b, json ? ",\n" : "\n");
    if (json) luaL_addstring(&b, "    [");
    for (lua_Integer j = 1; j <= ncol; j++) {
      if (j > 1) luaL_addstring(&b, json ? ", " : ",");
      lua_rawgeti(L, 1, i);
      int t = lua_rawgeti(L, -1, j);
      char num[64];
      int nlen = -1;
      const char *str = NULL;
      size_t slen = 0;
      if (t == LUA_TNUMBER) {
        nlen = fmt_number(L, -1, num, sizeof num, json ? "null" : NULL);
      } else if (t == LUA_TSTRING) {
        str = lua_tolstring(L, -1, &slen); /* stays alive: the row holds it */
      } else if (t == LUA_TBOOLEAN) {
        nlen = snprintf(num, sizeof num, "%s", lua_toboolean(L, -1) ? "true" : "false");
      } else if (t == LUA_TNIL) {
        nlen = snprintf(num, sizeof num, "%s", json ? "null" : "");
      } else {
        return luaL_error(L, "rows[%I][%I] is a %s, expected a number, string, boolean or nil",
                          (LUAI_UACINT)i, (LUAI_UACINT)j, lua_typename(L, t));
      }
      lua_pop(L, 2);
      if (str != NULL) {
        if (json)
          add_json_string(&b, str, slen);
        else
          add_csv_string(&b, str, slen);
      } else {
        luaL_addlstring(&b, num, (size_t)nlen);
      }
    }
    if (json) luaL_addchar(&b, ']');
  }
  luaL_pushresult(&b);
  return 1;
}

/* ------------------------------------------------------------ SHA-256 */
/* By GNU Nettle (a maintained implementation; the FIPS 180-4 test vectors
 * stay in tests/lua/test_batch.lua). */
static int l_sha256(lua_State *L) {
  size_t len;
  const uint8_t *s = (const uint8_t *)luaL_checklstring(L, 1, &len);
  struct sha256_ctx ctx;
  uint8_t d[SHA256_DIGEST_SIZE];
  sha256_init(&ctx);
  sha256_update(&ctx, len, s);
  sha256_digest(&ctx, sizeof d, d);
  char hex[2 * SHA256_DIGEST_SIZE + 1];
  for (size_t i = 0; i < sizeof d; i++) snprintf(hex + 2 * i, 3, "%02x", (unsigned)d[i]);
  lua_pushlstring(L, hex, 2 * SHA256_DIGEST_SIZE);
  return 1;
}

static const luaL_Reg batch_funcs[] = {
  {"_fmtnum", l_fmtnum}, {"_render_rows", l_render_rows}, {"_sha256", l_sha256}, {NULL, NULL}};

void lflapdyn_open_batch(lua_State *L) { luaL_setfuncs(L, batch_funcs, 0); }
