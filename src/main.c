/*
 * main.c -- the flapdyn command line and REPL, after Lua's own lua.c.
 *
 * Differences from lua.c, each for a reason:
 *  - the flapdyn library (C core + embedded Lua library) is loaded before any
 *    option runs, as the global `flapdyn` (and `help`);
 *  - a history file, Ctrl-C at the prompt clears the line (lua.c dies);
 *  - Ctrl-C during evaluation also sets the engine's interrupt flag, so long
 *    C loops stop too (a Lua hook cannot stop a pure C loop);
 *  - results are printed by flapdyn.repl.show (pretty tables, matrices);
 *  - Tab completes globals and fields, and file names inside a string;
 *  - a multi-line chunk is one history entry, in the file too (timestamps);
 *  - exit status 2 on a usage error, 128 + n when a script was stopped by
 *    signal n (SIGINT, SIGTERM, SIGHUP: each stops C loops and Lua code and
 *    lets the library's clean-ups run first).
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <sys/stat.h>
#include <unistd.h>

#include <readline/history.h>
#include <readline/readline.h>

#include "lauxlib.h"
#include "lua.h"
#include "lualib.h"

#include "flapdyn_err.h"
#include "lflapdyn_aux.h"

#if !defined(FLAPDYN_VERSION)
#define FLAPDYN_VERSION "0.0"
#endif

#define PROMPT1 "> "
#define PROMPT2 ">> "
#define HISTORY_MAX 1000

struct flapdyn_embedded {
  const char *name, *path, *src;
  size_t len;
  const char *bc; /* the same module precompiled at build time */
  size_t bclen;
};
extern const struct flapdyn_embedded flapdyn_embedded[];

static lua_State *globalL = NULL;
static const char *progname = "flapdyn";
static volatile sig_atomic_t sigint_seen = 0;   /* SIGINT/TERM/HUP during evaluation */
static volatile sig_atomic_t prompt_int = 0;    /* a SIGINT at the prompt */
static char *history_path = NULL;
static int line_cancelled = 0;                  /* Ctrl-C cleared the line */

/* ============================================================ messages */

static void print_usage(FILE *f) {
  fprintf(f,
          "usage: %s [options] [script [args]]\n"
          "Available options are:\n"
          "  -e chunk   execute string 'chunk'\n"
          "  -i         enter interactive mode after executing 'script'\n"
          "  -l mod     require library 'mod' into global 'mod'\n"
          "  -l g=mod   require library 'mod' into global 'g'\n"
          "  -q         quiet: no banner, progress bars or status messages\n"
          "  -v         show version information (also --version)\n"
          "  -W         turn warnings on\n"
          "  -E         ignore environment variables (FLAPDYN_INIT, FLAPDYN_PATH)\n"
          "  -h         show this help (also --help)\n"
          "  --         stop handling options\n"
          "  -          stop handling options and execute stdin\n"
          "  %s merge [-o FILE] SHARD...   join the outputs of a sharded run\n"
          "See flapdyn(1) and flapdyn-lua(7).\n",
          progname, progname);
}

static void l_message(const char *pname, const char *msg) {
  if (pname) fprintf(stderr, "%s: ", pname);
  fprintf(stderr, "%s\n", msg);
  fflush(stderr);
}

static int report(lua_State *L, int status) {
  if (status != LUA_OK) {
    size_t len;
    const char *msg = lua_tolstring(L, -1, &len);
    if (msg == NULL) {
      msg = "(error object is not a string)";
      len = strlen(msg);
    }
    /* the whole message: a NUL byte in it (from a user string) is shown as
       \0 instead of cutting the rest off */
    if (progname) fprintf(stderr, "%s: ", progname);
    for (const char *p = msg, *end = msg + len; p < end;) {
      const char *z = memchr(p, '\0', (size_t)(end - p));
      size_t n = z ? (size_t)(z - p) : (size_t)(end - p);
      fwrite(p, 1, n, stderr);
      if (z) fputs("\\0", stderr);
      p += n + (z ? 1 : 0);
    }
    fputc('\n', stderr);
    fflush(stderr);
    lua_pop(L, 1);
  }
  return status;
}

/* ============================================================ checked writes */

/* Standard output is flushed and closed with errors checked at exit, as GNU
   coreutils' close_stdout: a full disk or /dev/full must not pass for
   success (also after os.exit, hence atexit).  After a run that failed
   anyway (its error already reported, e.g. a write error raised by print),
   only the status stays non-zero. */
static int run_failed = 0;

static void close_stdout(void) {
  int bad = fflush(stdout) != 0 || ferror(stdout);
  int e = errno;
  /* as gnulib's close_stream: a closed descriptor (EBADF) with nothing
     left to write is no error (`flapdyn -e 'x = 1' >&-`) */
  if (fclose(stdout) != 0 && !bad && errno != EBADF) {
    bad = 1;
    e = errno;
  }
  if (bad) {
    if (run_failed) _exit(EXIT_FAILURE);
    fprintf(stderr, "%s: write error on standard output: %s\n", progname ? progname : "flapdyn",
            e ? strerror(e) : "unknown error");
    fflush(stderr);
    _exit(EXIT_FAILURE);
  }
}

/* print, as Lua's, but a failed write raises an error (Lua ignores it). */
static int l_checked_print(lua_State *L) {
  int n = lua_gettop(L);
  for (int i = 1; i <= n; i++) {
    size_t l;
    const char *s = luaL_tolstring(L, i, &l);
    if (i > 1) fputc('\t', stdout);
    fwrite(s, 1, l, stdout);
    lua_pop(L, 1);
  }
  fputc('\n', stdout);
  errno = 0;
  if (fflush(stdout) != 0 || ferror(stdout)) {
    int e = errno;
    clearerr(stdout); /* reported here; close_stdout reports later failures */
    return luaL_error(L, "print: write error on standard output: %s", e ? strerror(e) : "unknown error");
  }
  return 0;
}

/* ============================================================ Ctrl-C */

static void lstop(lua_State *L, lua_Debug *ar) {
  (void)ar;
  lua_sethook(L, NULL, 0, 0);
  luaL_error(L, "interrupted!");
}

/* During evaluation: stop Lua code through a hook and C loops through the
   engine's flag; a second Ctrl-C kills the process (SIG_DFL), as in lua.c.
   A repeated SIGTERM or SIGHUP does not: timeout(1) signals its child and
   then its whole process group, and the second signal must not cut the
   clean-ups and the "interrupted!" report short (SIGKILL still ends it). */
static void laction(int i) {
  int flag = LUA_MASKCALL | LUA_MASKRET | LUA_MASKLINE | LUA_MASKCOUNT;
  if (i == SIGINT) signal(i, SIG_DFL);
  sigint_seen = i;
  flapdyn_interrupt();
  lua_sethook(globalL, lstop, flag, 1);
}

/* At the prompt: only note it; repl_getc clears the line. */
static void prompt_action(int i) {
  (void)i;
  prompt_int = 1;
}

/* Readline's input function at the prompt.  SIGINT stays blocked while
   readline runs and is let through only inside pselect, atomically, so a
   Ctrl-C is always seen here: one that arrived while readline was busy
   (redisplay, completion) waits for the pselect instead of being handled
   where no one looks (a fixed delay in the REPL test lost it under load).
   rl_check_signals runs readline's own SIGINT handling (echo ^C, reset its
   state), which re-raises the signal to prompt_action. */
static int repl_getc(FILE *stream) {
  int fd = fileno(stream);
  for (;;) {
    rl_check_signals();
    if (prompt_int) {
      prompt_int = 0;
      line_cancelled = 1; /* loadline drops a pending chunk */
      rl_replace_line("", 0);
      rl_crlf();
      rl_set_prompt(PROMPT1);
      rl_on_new_line();
      rl_redisplay();
      continue;
    }
    sigset_t open;
    sigprocmask(SIG_BLOCK, NULL, &open);
    sigdelset(&open, SIGINT);
    fd_set in;
    FD_ZERO(&in);
    FD_SET(fd, &in);
    int n = pselect(fd + 1, &in, NULL, NULL, NULL, &open);
    if (n < 0) {
      if (errno == EINTR) continue;
      return READERR;
    }
    unsigned char c;
    ssize_t k = read(fd, &c, 1);
    if (k == 1) return c;
    if (k == 0) return EOF;
    if (errno != EINTR && errno != EAGAIN) return READERR;
  }
}

static void set_signal(int sig, void (*handler)(int)) {
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  sigaction(sig, &sa, NULL);
}

/* ============================================================ running code */

/* Error reports.  A deliberate error -- raised by error() or by a C function
   (luaL_error, a bad argument), the library's usage errors among them -- is
   shown as `file:line: message` at the user's line (the innermost frame
   that is not the flapdyn library's Lua code or C), without a traceback: a
   library position (lua/flapdyn/x.lua:N:) in front of the message is
   replaced by the user's.  A runtime error inside the library's own Lua code
   (attempt to index a nil value, ...) is an internal error: traceback.
   -v or FLAPDYN_TRACEBACK=1: always a traceback. */
static int traceback_always = 0;

static int is_lib_source(const char *src, size_t len) {
  static const char *const marks[] = {"lua/flapdyn/", "lua/5.4/flapdyn/"};
  for (size_t i = 0; i < sizeof marks / sizeof *marks; i++) {
    size_t m = strlen(marks[i]);
    for (size_t k = 0; k + m <= len; k++)
      if (memcmp(src + k, marks[i], m) == 0) return 1;
  }
  return 0;
}

/* Length of a leading "chunk:line: " position in msg (0 if none). */
static size_t position_len(const char *msg, size_t *chunklen) {
  const char *c = strchr(msg, ':');
  if (c == NULL || c == msg || memchr(msg, '\n', (size_t)(c - msg)) != NULL) return 0;
  const char *d = c + 1;
  while (*d >= '0' && *d <= '9') d++;
  if (d == c + 1 || d[0] != ':' || d[1] != ' ') return 0;
  *chunklen = (size_t)(c - msg);
  return (size_t)(d + 2 - msg);
}

static int msghandler(lua_State *L) {
  const char *msg = lua_tostring(L, 1);
  if (msg == NULL) {
    if (luaL_callmeta(L, 1, "__tostring") && lua_type(L, -1) == LUA_TSTRING) return 1;
    msg = lua_pushfstring(L, "(error object is a %s value)", luaL_typename(L, 1));
    luaL_traceback(L, L, msg, 1);
    return 1;
  }
  if (traceback_always) {
    luaL_traceback(L, L, msg, 1);
    return 1;
  }
  lua_Debug ar;
  if (lua_getstack(L, 1, &ar) && lua_getinfo(L, "S", &ar) && strcmp(ar.what, "C") != 0 &&
      is_lib_source(ar.source, strlen(ar.source))) {
    luaL_traceback(L, L, lua_pushfstring(L, "%s\n(an internal error of flapdyn; please report it)", msg), 1);
    return 1;
  }
  size_t chunklen = 0, plen = position_len(msg, &chunklen);
  if (plen > 0 && !is_lib_source(msg, chunklen)) return 1; /* a user position already */
  size_t mlen;
  lua_tolstring(L, 1, &mlen);
  lua_pushlstring(L, msg + plen, mlen - plen); /* the body, NUL bytes and all */
  for (int level = 1; lua_getstack(L, level, &ar); level++) {
    if (!lua_getinfo(L, "Sl", &ar)) break;
    if (ar.currentline > 0 && !is_lib_source(ar.source, strlen(ar.source))) {
      lua_pushfstring(L, "%s:%d: ", ar.short_src, ar.currentline);
      lua_insert(L, -2);
      lua_concat(L, 2);
      return 1;
    }
  }
  return 1;
}

static int docall(lua_State *L, int narg, int nres) {
  int base = lua_gettop(L) - narg;
  lua_pushcfunction(L, msghandler);
  lua_insert(L, base);
  globalL = L;
  flapdyn_interrupt_clear();
  /* SIGTERM and SIGHUP (what timeout, kill and SLURM send) stop the
     evaluation as Ctrl-C does, so the error unwinds through the library's
     clean-ups (the atomic writer removes its temporary); then the process
     ends with 128 + the signal's number, even in the REPL. */
  set_signal(SIGINT, laction);
  set_signal(SIGTERM, laction);
  set_signal(SIGHUP, laction);
  int status = lua_pcall(L, narg, nres, base);
  int sig = sigint_seen;
  int stopping = sig == SIGTERM || sig == SIGHUP;
  set_signal(SIGINT, SIG_DFL);
  set_signal(SIGTERM, stopping ? SIG_IGN : SIG_DFL); /* report, then exit below */
  set_signal(SIGHUP, stopping ? SIG_IGN : SIG_DFL);
  flapdyn_interrupt_clear();
  lua_remove(L, base);
  if (stopping) {
    if (status != LUA_OK) report(L, status);
    lua_settop(L, 0);
    fflush(NULL);
    exit(128 + sig); /* close_stdout runs */
  }
  return status;
}

static int dochunk(lua_State *L, int status) {
  if (status == LUA_OK) status = docall(L, 0, 0);
  return report(L, status);
}

static int dofile(lua_State *L, const char *name) {
  return dochunk(L, luaL_loadfile(L, name));
}

static int dostring(lua_State *L, const char *s, const char *name) {
  return dochunk(L, luaL_loadbuffer(L, s, strlen(s), name));
}

/* -l [g=]mod */
static int dolibrary(lua_State *L, char *globname) {
  char *modname = strchr(globname, '=');
  if (modname == NULL)
    modname = globname;
  else {
    *modname = '\0';
    modname++;
  }
  lua_getglobal(L, "require");
  lua_pushstring(L, modname);
  int status = docall(L, 1, 1);
  if (status == LUA_OK) lua_setglobal(L, globname);
  return report(L, status);
}

static int pushargs(lua_State *L) {
  if (lua_getglobal(L, "arg") != LUA_TTABLE) luaL_error(L, "'arg' is not a table");
  int n = (int)luaL_len(L, -1);
  luaL_checkstack(L, n + 3, "too many arguments to script");
  int i;
  for (i = 1; i <= n; i++) lua_rawgeti(L, -i, i);
  lua_remove(L, -i);
  return n;
}

/* A script from stdin: read whole, kept in the registry as
   "flapdyn.stdin_script" (the run id of a sharded run hashes the script's
   text, flapdyn.emit), then loaded as luaL_loadfile would: a first line
   starting with '#' skipped (its newline kept for the line numbers). */
static int load_stdin(lua_State *L) {
  luaL_Buffer b;
  luaL_buffinit(L, &b);
  size_t n;
  do {
    char *p = luaL_prepbuffer(&b);
    n = fread(p, 1, LUAL_BUFFERSIZE, stdin);
    luaL_addsize(&b, n);
  } while (n == LUAL_BUFFERSIZE);
  if (ferror(stdin)) {
    lua_pushfstring(L, "cannot read stdin: %s", strerror(errno));
    return LUA_ERRFILE;
  }
  luaL_pushresult(&b);
  lua_pushvalue(L, -1);
  lua_setfield(L, LUA_REGISTRYINDEX, "flapdyn.stdin_script");
  size_t len;
  const char *text = lua_tolstring(L, -1, &len);
  size_t skip = 0;
  if (len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0) skip = 3; /* a UTF-8 BOM, as lua.c */
  if (skip < len && text[skip] == '#') {
    while (skip < len && text[skip] != '\n') skip++;
  }
  int status = luaL_loadbuffer(L, text + skip, len - skip, "=stdin");
  lua_remove(L, -2);
  return status;
}

static int handle_script(lua_State *L, char **argv) {
  const char *fname = argv[0];
  if (strcmp(fname, "-") == 0 && strcmp(argv[-1], "--") != 0) fname = NULL; /* stdin */
  int status = fname == NULL ? load_stdin(L) : luaL_loadfile(L, fname);
  if (status == LUA_OK) {
    int n = pushargs(L);
    status = docall(L, n, LUA_MULTRET);
  }
  return report(L, status);
}

/* ============================================================ options */

#define has_error 1
#define has_i 2
#define has_v 4
#define has_e 8
#define has_E 16
#define has_q 32
#define has_h 64
#define has_tb 128 /* -v or --version given (not implied by -i): tracebacks */

static int collectargs(char **argv, int *first) {
  int args = 0;
  int i;
  if (argv[0] == NULL) { /* no program name */
    *first = -1;
    return 0;
  }
  *first = 1;
  for (i = 1; argv[i] != NULL; i++) {
    *first = i;
    if (argv[i][0] != '-') return args;
    if (strcmp(argv[i], "--version") == 0) {
      args |= has_v | has_tb;
      continue;
    }
    if (strcmp(argv[i], "--help") == 0) {
      args |= has_h;
      continue;
    }
    switch (argv[i][1]) {
      case '-':
        if (argv[i][2] != '\0') return has_error;
        *first = i + 1;
        return args;
      case '\0':
        return args;
      case 'E':
        if (argv[i][2] != '\0') return has_error;
        args |= has_E;
        break;
      case 'i':
        if (argv[i][2] != '\0') return has_error;
        args |= has_i | has_v;
        break;
      case 'v':
        if (argv[i][2] != '\0') return has_error;
        args |= has_v | has_tb;
        break;
      case 'q':
        if (argv[i][2] != '\0') return has_error;
        args |= has_q;
        break;
      case 'W':
        if (argv[i][2] != '\0') return has_error;
        break;
      case 'h':
        if (argv[i][2] != '\0') return has_error;
        args |= has_h;
        break;
      case 'e':
        args |= has_e; /* FALLTHROUGH */
      case 'l':
        if (argv[i][2] == '\0') {
          i++;
          if (argv[i] == NULL || argv[i][0] == '-') return has_error;
        }
        break;
      default:
        return has_error;
    }
  }
  *first = i; /* no script name */
  return args;
}

static int runargs(lua_State *L, char **argv, int n) {
  for (int i = 1; i < n; i++) {
    int option = argv[i][1];
    if (argv[i][0] != '-' || option == '-') continue;
    if (option == 'W') lua_warning(L, "@on", 0); /* as lua.c: in order with -e, -l */
    if (option == 'e' || option == 'l') {
      char *extra = argv[i] + 2;
      if (*extra == '\0') extra = argv[++i];
      int status = option == 'e' ? dostring(L, extra, "=(command line)") : dolibrary(L, extra);
      if (status != LUA_OK) return 0;
    }
  }
  return 1;
}

static void createargtable(lua_State *L, char **argv, int argc, int script) {
  if (script == argc) script = 0;
  int narg = argc - (script + 1);
  lua_createtable(L, narg, script + 1);
  for (int i = 0; i < argc; i++) {
    lua_pushstring(L, argv[i]);
    lua_rawseti(L, -2, i - script);
  }
  lua_setglobal(L, "arg");
}

static void print_version(void) {
  printf("flapdyn %s -- flight dynamics of hovering flapping-wing insects (%s)\n",
         FLAPDYN_VERSION, LUA_RELEASE);
  fflush(stdout);
}

/* ============================================================ library */

/* package.searchers entry: the Lua library compiled into the binary. */
static int search_embedded(lua_State *L) {
  const char *name = luaL_checkstring(L, 1);
  for (const struct flapdyn_embedded *e = flapdyn_embedded; e->name != NULL; e++) {
    if (strcmp(e->name, name) == 0) {
      lua_pushfstring(L, "@%s", e->path);
      /* bytecode first (faster start-up); the source if this Lua refuses it */
      if (luaL_loadbufferx(L, e->bc, e->bclen, lua_tostring(L, -1), "b") == LUA_OK) {
        lua_pushstring(L, e->path);
        return 2;
      }
      lua_pop(L, 1);
      if (luaL_loadbufferx(L, e->src, e->len, lua_tostring(L, -1), "t") != LUA_OK)
        return luaL_error(L, "error loading embedded module '%s':\n\t%s", name,
                          lua_tostring(L, -1));
      lua_pushstring(L, e->path);
      return 2;
    }
  }
  lua_pushfstring(L, "no embedded module '%s'", name);
  return 1;
}

static void openflapdyn(lua_State *L, int noenv) {
  luaL_getsubtable(L, LUA_REGISTRYINDEX, LUA_PRELOAD_TABLE);
  lua_pushcfunction(L, luaopen_flapdyn_core);
  lua_setfield(L, -2, "flapdyn.core");
  lua_pop(L, 1);
  /* package.searchers: preload, embedded, path, cpath, ... */
  lua_getglobal(L, "package");
  lua_getfield(L, -1, "searchers");
  lua_Integer n = luaL_len(L, -1);
  for (lua_Integer i = n; i >= 2; i--) {
    lua_rawgeti(L, -1, i);
    lua_rawseti(L, -2, i + 1);
  }
  lua_pushcfunction(L, search_embedded);
  lua_rawseti(L, -2, 2);
  lua_pop(L, 1);
  /* FLAPDYN_PATH directories in front of package.path (user modules, species) */
  const char *fp = noenv ? NULL : getenv("FLAPDYN_PATH");
  if (fp != NULL && *fp) {
    luaL_Buffer b;
    luaL_buffinit(L, &b);
    const char *p = fp;
    while (*p) {
      const char *end = strchr(p, ':');
      size_t len = end ? (size_t)(end - p) : strlen(p);
      if (len > 0 && (memchr(p, ';', len) != NULL || memchr(p, '?', len) != NULL)) {
        /* ';' separates and '?' substitutes in package.path: such an entry
           would splice patterns of its own */
        fprintf(stderr, "%s: FLAPDYN_PATH entry '%.*s' contains ';' or '?', ignored\n", progname,
                (int)len, p);
      } else if (len > 0) {
        luaL_addlstring(&b, p, len);
        luaL_addstring(&b, "/?.lua;");
        luaL_addlstring(&b, p, len);
        luaL_addstring(&b, "/?/init.lua;");
      }
      p += len + (end ? 1 : 0);
    }
    lua_getfield(L, -2, "path");
    luaL_addvalue(&b);
    luaL_pushresult(&b);
    lua_setfield(L, -2, "path");
  }
  lua_pop(L, 1);
  lua_getglobal(L, "require");
  lua_pushliteral(L, "flapdyn");
  lua_call(L, 1, 1);
  lua_pushvalue(L, -1);
  lua_setglobal(L, "flapdyn");
  lua_getfield(L, -1, "help");
  lua_setglobal(L, "help");
  lua_pop(L, 1);
}

static int handle_luainit(lua_State *L) {
  const char *name = "=FLAPDYN_INIT";
  const char *init = getenv("FLAPDYN_INIT");
  if (init == NULL) return LUA_OK;
  if (init[0] == '@') return dofile(L, init + 1);
  return dostring(L, init, name);
}

/* ============================================================ REPL */

static const char *get_prompt(lua_State *L, int firstline) {
  if (lua_getglobal(L, firstline ? "_PROMPT" : "_PROMPT2") == LUA_TNIL)
    return firstline ? PROMPT1 : PROMPT2;
  const char *p = luaL_tolstring(L, -1, NULL);
  lua_remove(L, -2);
  return p;
}

#define EOFMARK "<eof>"
#define marklen (sizeof(EOFMARK) / sizeof(char) - 1)

static int incomplete(lua_State *L, int status) {
  if (status == LUA_ERRSYNTAX) {
    size_t lmsg;
    const char *msg = lua_tolstring(L, -1, &lmsg);
    if (lmsg >= marklen && strcmp(msg + lmsg - marklen, EOFMARK) == 0) {
      lua_pop(L, 1);
      return 1;
    }
  }
  return 0;
}

/* Read a line; push it.  Returns 0 at end of input. */
static int pushline(lua_State *L, int firstline) {
  const char *prmt = get_prompt(L, firstline);
  sigset_t intr, saved;
  sigemptyset(&intr);
  sigaddset(&intr, SIGINT);
  set_signal(SIGINT, prompt_action);
  prompt_int = 0;
  line_cancelled = 0;
  sigprocmask(SIG_BLOCK, &intr, &saved); /* let through in repl_getc only */
  char *b = readline(prmt);
  sigprocmask(SIG_SETMASK, &saved, NULL);
  set_signal(SIGINT, SIG_DFL);
  lua_pop(L, 1); /* prompt */
  if (b == NULL) return 0;
  /* the whole line, however long (lua.c cut lines at its buffer's size and
     ran the rest as the next line) */
  size_t l = strlen(b);
  if (l > 0 && b[l - 1] == '\n') b[--l] = '\0';
  if (firstline && b[0] == '=')
    lua_pushfstring(L, "return %s", b + 1);
  else
    lua_pushlstring(L, b, l);
  free(b);
  return 1;
}

static void saveline(const char *line) {
  if (line[0] == '\0') return;
  add_history(line);
  if (history_path != NULL) append_history(1, history_path);
}

static int addreturn(lua_State *L) {
  const char *line = lua_tostring(L, -1);
  const char *retline = lua_pushfstring(L, "return %s;", line);
  int status = luaL_loadbuffer(L, retline, strlen(retline), "=stdin");
  if (status == LUA_OK) {
    lua_remove(L, -2);
    if (line[0] != '\0') saveline(line);
  } else
    lua_pop(L, 2);
  return status;
}

/* Returns -2 when Ctrl-C cancelled the chunk: the new line is then at index 1. */
static int multiline(lua_State *L) {
  for (;;) {
    size_t len;
    const char *line = lua_tolstring(L, 1, &len);
    int status = luaL_loadbuffer(L, line, len, "=stdin");
    if (!incomplete(L, status) || !pushline(L, 0)) {
      saveline(line);
      return status;
    }
    if (line_cancelled) {
      lua_replace(L, 1);
      return -2;
    }
    lua_pushliteral(L, "\n");
    lua_insert(L, -2);
    lua_concat(L, 3);
  }
}

static int loadline(lua_State *L) {
  int status;
  lua_settop(L, 0);
  if (!pushline(L, 1)) return -1;
  do {
    status = addreturn(L);
    if (status != LUA_OK) status = multiline(L);
  } while (status == -2);
  lua_remove(L, 1);
  return status;
}

static void l_print(lua_State *L) {
  int n = lua_gettop(L);
  if (n > 0) {
    luaL_checkstack(L, LUA_MINSTACK, "too many results to print");
    lua_getglobal(L, "flapdyn");
    if (lua_type(L, -1) == LUA_TTABLE) {
      lua_getfield(L, -1, "repl");
      lua_remove(L, -2);
      if (lua_type(L, -1) == LUA_TTABLE) {
        lua_getfield(L, -1, "show");
        lua_remove(L, -2);
      }
    }
    if (!lua_isfunction(L, -1)) {
      lua_pop(L, 1);
      lua_getglobal(L, "print");
    }
    lua_insert(L, 1);
    if (lua_pcall(L, n, 0, 0) != LUA_OK)
      l_message(progname, lua_pushfstring(L, "error calling 'print' (%s)", lua_tostring(L, -1)));
  }
}

/* Tab completion: ask flapdyn.repl.complete(word) for the candidates. */
static char **completions = NULL;

static char *complete_gen(const char *text, int state) {
  static size_t idx;
  (void)text;
  if (state == 0) idx = 0;
  if (completions == NULL || completions[idx] == NULL) return NULL;
  return strdup(completions[idx++]);
}

static void free_completions(void) {
  if (completions == NULL) return;
  for (size_t i = 0; completions[i] != NULL; i++) free(completions[i]);
  free(completions);
  completions = NULL;
}

static char **complete(const char *text, int start, int end) {
  (void)start;
  (void)end;
  lua_State *L = globalL;
  rl_attempted_completion_over = 1;
  rl_completion_append_character = '\0';
  free_completions();
  /* inside a string literal: file names (readline found the open quote) */
  if (rl_completion_quote_character == '"' || rl_completion_quote_character == '\'') {
    rl_filename_completion_desired = 1;
    return rl_completion_matches(text, rl_filename_completion_function);
  }
  if (L == NULL) return NULL;
  int top = lua_gettop(L);
  lua_getglobal(L, "flapdyn");
  if (lua_type(L, -1) == LUA_TTABLE && lua_getfield(L, -1, "repl") == LUA_TTABLE &&
      lua_getfield(L, -1, "complete") == LUA_TFUNCTION) {
    lua_pushstring(L, text);
    if (lua_pcall(L, 1, 1, 0) == LUA_OK && lua_type(L, -1) == LUA_TTABLE) {
      lua_Integer n = luaL_len(L, -1);
      if (n > 0 && n < 100000) {
        completions = calloc((size_t)n + 1, sizeof *completions);
        size_t k = 0;
        for (lua_Integer i = 1; completions && i <= n; i++) {
          if (lua_rawgeti(L, -1, i) == LUA_TSTRING) completions[k++] = strdup(lua_tostring(L, -1));
          lua_pop(L, 1);
        }
      }
    }
  }
  lua_settop(L, top);
  if (completions == NULL || completions[0] == NULL) return NULL;
  return rl_completion_matches(text, complete_gen);
}

static void init_history(void) {
  if (!isatty(STDIN_FILENO)) return;
  const char *p = getenv("FLAPDYN_HISTORY");
  char buf[4096];
  if (p == NULL || *p == '\0') {
    const char *xdg = getenv("XDG_STATE_HOME"), *home = getenv("HOME");
    if (xdg != NULL && *xdg)
      snprintf(buf, sizeof buf, "%s/flapdyn_history", xdg);
    else if (home != NULL && *home)
      snprintf(buf, sizeof buf, "%s/.flapdyn_history", home);
    else
      return;
    p = buf;
  }
  history_path = strdup(p);
  if (history_path == NULL) return;
  /* A multi-line chunk is one entry: timestamp lines ("#<time>") mark where
     each entry starts, so the file keeps it whole (bash does the same).
     A file of an older flapdyn (no timestamps, one entry per line) is read
     line by line and rewritten with timestamps. */
  history_comment_char = '#';
  history_write_timestamps = 1;
  FILE *hf = fopen(history_path, "r");
  int c0 = hf ? fgetc(hf) : EOF, c1 = hf ? fgetc(hf) : EOF;
  if (hf) fclose(hf);
  int stamped = c0 == '#' && c1 >= '0' && c1 <= '9';
  history_multiline_entries = stamped;
  if (read_history(history_path) != 0) {
    if (errno == ENOENT) write_history(history_path);
  } else if (!stamped && c0 != EOF)
    write_history(history_path);
  history_multiline_entries = 1;
  history_truncate_file(history_path, HISTORY_MAX);
}

static void doREPL(lua_State *L) {
  int status;
  const char *oldprogname = progname;
  progname = NULL;
  rl_readline_name = "flapdyn";
  rl_getc_function = repl_getc;
  rl_attempted_completion_function = complete;
  rl_basic_word_break_characters = " \t\n\"\\'`@$><=;|&{(,+-*/%^#~[]";
  rl_completer_quote_characters = "\"'"; /* Tab in a string completes file names */
  init_history();
  globalL = L;
  while ((status = loadline(L)) != -1) {
    if (status == LUA_OK) status = docall(L, 0, LUA_MULTRET);
    if (status == LUA_OK)
      l_print(L);
    else
      report(L, status);
  }
  lua_settop(L, 0);
  fputs("\n", stdout);
  fflush(stdout);
  free(history_path);
  history_path = NULL;
  free_completions();
  progname = oldprogname;
}

/* ============================================================ main */

static int pmain(lua_State *L) {
  int argc = (int)lua_tointeger(L, 1);
  char **argv = (char **)lua_touserdata(L, 2);
  int script;
  int args = collectargs(argv, &script);
  int *usage = (int *)lua_touserdata(L, 3);
  luaL_checkversion(L);
  if (argv[0] && argv[0][0]) progname = "flapdyn";
  if (args == has_error) {
    const char *bad = argv[script];
    if (bad[1] == 'e' || bad[1] == 'l')
      fprintf(stderr, "%s: '%s' needs argument\n", progname, bad);
    else
      fprintf(stderr, "%s: unrecognized option '%s'\n", progname, bad);
    print_usage(stderr);
    *usage = 1;
    return 0;
  }
  if (args & has_h) {
    print_usage(stdout);
    lua_pushboolean(L, 1);
    return 1;
  }
  if (args & has_E) { /* as lua.c: package ignores LUA_PATH, LUA_CPATH (and _5_4) */
    lua_pushboolean(L, 1);
    lua_setfield(L, LUA_REGISTRYINDEX, "LUA_NOENV");
  }
  luaL_openlibs(L);
  if (args & has_tb) traceback_always = 1;
  if (!(args & has_E)) {
    const char *tb = getenv("FLAPDYN_TRACEBACK");
    if (tb != NULL && strcmp(tb, "1") == 0) traceback_always = 1;
  }
  lua_pushcfunction(L, l_checked_print);
  lua_setglobal(L, "print");
  if (script > 0 && script < argc && strcmp(argv[script], "merge") == 0 && access("merge", F_OK) != 0) {
    /* `flapdyn merge ...`: the shard-merging tool (flapdyn.merge.merge_main);
       it runs no user code, so FLAPDYN_INIT is not run: say so */
    if (!(args & has_E) && getenv("FLAPDYN_INIT") != NULL && !(args & has_q))
      fprintf(stderr, "%s merge: FLAPDYN_INIT is ignored (merge runs no user code)\n", progname);
    createargtable(L, argv, argc, script);
    openflapdyn(L, args & has_E);
    lua_getglobal(L, "require");
    lua_pushliteral(L, "flapdyn.merge");
    int st = docall(L, 1, 1);
    if (st == LUA_OK) {
      lua_getfield(L, -1, "merge_main");
      lua_getglobal(L, "arg");
      st = docall(L, 1, 1);
    }
    if (report(L, st) != LUA_OK) return 0;
    *usage = (int)lua_tointeger(L, -1) == 2;
    lua_pushboolean(L, lua_tointeger(L, -1) == 0);
    return 1;
  }
  createargtable(L, argv, argc, script);
  openflapdyn(L, args & has_E);
  if (args & has_q) { /* -q: scripts and progress bars stay quiet too */
    lua_getglobal(L, "flapdyn");
    lua_pushboolean(L, 1);
    lua_setfield(L, -2, "quiet");
    lua_pop(L, 1);
  }
  lua_gc(L, LUA_GCRESTART);
  lua_gc(L, LUA_GCGEN, 0, 0);
  if (args & has_v) print_version();
  if (!(args & has_E) && handle_luainit(L) != LUA_OK) return 0;
  if (script < 1) script = argc;
  if (!runargs(L, argv, script)) return 0;
  if (script < argc) {
    if (handle_script(L, argv + script) != LUA_OK) return 0;
  }
  if (args & has_i)
    doREPL(L);
  else if (script == argc && !(args & (has_e | has_v))) {
    if (isatty(STDIN_FILENO)) {
      if (!(args & has_q)) print_version();
      doREPL(L);
    } else if (dofile(L, NULL) != LUA_OK)
      return 0;
  }
  lua_pushboolean(L, 1);
  return 1;
}

int main(int argc, char **argv) {
  lua_State *L = luaL_newstate();
  if (L == NULL) {
    l_message(argv[0], "cannot create state: not enough memory");
    return EXIT_FAILURE;
  }
  int usage = 0;
  atexit(close_stdout);
  lua_gc(L, LUA_GCSTOP);
  lua_pushcfunction(L, &pmain);
  lua_pushinteger(L, argc);
  lua_pushlightuserdata(L, argv);
  lua_pushlightuserdata(L, &usage);
  int status = lua_pcall(L, 3, 1, 0);
  int result = lua_toboolean(L, -1);
  report(L, status);
  lua_close(L);
  if (usage) return 2;
  if (result && status == LUA_OK) return EXIT_SUCCESS;
  run_failed = 1;
  return sigint_seen ? 128 + sigint_seen : EXIT_FAILURE;
}
