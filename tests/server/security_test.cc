// A shared server, tried as its users would: TLS (a CA made here with the openssl CLI), tokens
// and owners, the address rule, SIGHUP reload, one port for port 0. Real demd and demctl.
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/server/demd_process.h"

namespace dem {
namespace {

constexpr const char* kAlice = "alice-token-0123456789";
constexpr const char* kBob = "bob-token-0123456789ab";
constexpr const char* kAdmin = "admin-token-0123456789";

std::string Tokens() {
  return std::string("# lab tokens\n") + kAlice + " alice user\n" + kBob + " bob user  # b\n" +
         kAdmin + " root admin\n";
}

void WriteFile(const std::string& path, const std::string& text, mode_t mode) {
  std::ofstream(path) << text;
  chmod(path.c_str(), mode);
}

// A CA, a server certificate for 127.0.0.1 and a client certificate, all signed by the CA.
void MakeCertificates(const testing::TempDir& dir) {
  const std::string d = dir.path().string();
  const std::string cmd =
      "cd " + d +
      " && openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 2 "
      "-subj /CN=test-ca 2>/dev/null"
      " && openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr "
      "-subj /CN=127.0.0.1 2>/dev/null"
      " && printf 'subjectAltName=IP:127.0.0.1,DNS:localhost' > san.ext"
      " && openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial "
      "-out server.pem -days 2 -extfile san.ext 2>/dev/null"
      " && openssl req -newkey rsa:2048 -nodes -keyout client.key -out client.csr "
      "-subj /CN=client 2>/dev/null"
      " && openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial "
      "-out client.pem -days 2 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "openssl failed";
}

std::string Submit(const std::string& server, const std::string& flags) {
  return Trim(Demctl(server, flags + " submit --fill 0.05 --rpm 60 --d 8mm --settle-time 0.05 "
                                     "--warmup-revolutions 0 --sample-revolutions 0.02 --threads 1")
                  .out);
}

TEST(SecurityTest, TokensGiveEachUserOnlyTheirOwnJobs) {
  testing::TempDir dir;
  WriteFile(dir / "tokens", Tokens(), 0600);
  DemdProcess demd(dir / "data", 1, {"--tokens", dir / "tokens"});
  const std::string s = demd.address();
  const std::string alice = std::string("--token ") + kAlice;
  const std::string bob = std::string("--token ") + kBob;

  EXPECT_EQ(Demctl(s, "list").exit_code, 9) << "no token: UNAUTHENTICATED";
  EXPECT_EQ(HealthStatus(s), 1) << "health needs no token";
  EXPECT_EQ(Demctl(s, "--token wrong-token-000000000 list").exit_code, 9);
  const std::string id = Submit(s, alice);
  ASSERT_EQ(id.rfind("j-", 0), 0u) << id;
  ASSERT_EQ(Demctl(s, alice + " watch " + id).exit_code, 0);

  // Bob: the job does not exist for him, whatever he tries.
  EXPECT_EQ(Demctl(s, bob + " status " + id).exit_code, 4);
  EXPECT_EQ(Demctl(s, bob + " watch " + id).exit_code, 4);
  EXPECT_EQ(Demctl(s, bob + " fetch " + id + " -o " + (dir / "x.h5")).exit_code, 4);
  EXPECT_EQ(Demctl(s, bob + " delete " + id).exit_code, 4);
  EXPECT_EQ(Demctl(s, bob + " list").out.find(id), std::string::npos);
  EXPECT_EQ(Demctl(s, bob + " list --owner alice").exit_code, 5) << "users list only their own";

  // Alice and the admin see it; its owner is alice.
  EXPECT_NE(Demctl(s, alice + " list").out.find(id), std::string::npos);
  const CommandResult admin = Demctl(s, std::string("--token ") + kAdmin + " status " + id);
  EXPECT_EQ(admin.exit_code, 0);
  EXPECT_NE(admin.out.find("alice"), std::string::npos) << admin.out;
  EXPECT_EQ(Demctl(s, alice + " fetch " + id + " -o " + (dir / "a.h5")).exit_code, 0);

  // A token added to the file works after SIGHUP, without a restart; the token file may also be
  // given to demctl as a file.
  WriteFile(dir / "tokens", Tokens() + "carol-token-0123456789 carol user\n", 0600);
  WriteFile(dir / "carol", "carol-token-0123456789\n", 0600);
  EXPECT_EQ(Demctl(s, "--token-file " + (dir / "carol") + " list").exit_code, 9);
  kill(demd.pid(), SIGHUP);
  ASSERT_TRUE(testing::WaitFor(
      [&] { return Demctl(s, "--token-file " + (dir / "carol") + " list").exit_code == 0; },
      std::chrono::seconds(10)));
  // A broken file on SIGHUP keeps the old tokens in force.
  WriteFile(dir / "tokens", "only-two-fields alice\n", 0600);
  kill(demd.pid(), SIGHUP);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(Demctl(s, alice + " list").exit_code, 0);
  EXPECT_NE(demd.Log().find("tokens not reloaded"), std::string::npos);
}

TEST(SecurityTest, ATokenFileOthersCanReadIsRefused) {
  testing::TempDir dir;
  WriteFile(dir / "tokens", Tokens(), 0644);
  const CommandResult r =
      RunCommand(std::string(DEMD_PATH) + " serve --listen 127.0.0.1:0 --data-dir " +
                 (dir / "data") + " --tokens " + (dir / "tokens") + " 2>&1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("chmod 600"), std::string::npos) << r.out;
}

TEST(SecurityTest, AnAddressBeyondLoopbackNeedsTlsAndTokensOrInsecure) {
  testing::TempDir dir;
  const CommandResult r = RunCommand(
      std::string(DEMD_PATH) + " serve --listen 0.0.0.0:0 --data-dir " + (dir / "data") + " 2>&1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--insecure"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("TLS"), std::string::npos) << r.out;
  // With --insecure it serves, and says so.
  testing::TempDir dir2;
  DemdProcess demd(dir2 / "data", 1, {"--listen", "0.0.0.0:0", "--insecure"});
  EXPECT_EQ(Demctl(demd.address(), "list").exit_code, 0);
  EXPECT_NE(demd.Log().find("--insecure: listening on 0.0.0.0"), std::string::npos);
}

// The listening sockets of `pid`: socket inodes of its fds that /proc/net/tcp* lists as LISTEN.
int ListeningSockets(pid_t pid) {
  std::set<std::string> inodes;
  for (const auto& e :
       std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/fd")) {
    std::error_code ec;
    const std::string target = std::filesystem::read_symlink(e.path(), ec).string();
    if (target.rfind("socket:[", 0) == 0) inodes.insert(target.substr(8, target.size() - 9));
  }
  int listening = 0;
  for (const char* table : {"/proc/net/tcp", "/proc/net/tcp6"}) {
    std::ifstream in(table);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::istringstream f(line);
      std::string sl, local, remote, state, queues, timer, retr, uid, timeout, inode;
      f >> sl >> local >> remote >> state >> queues >> timer >> retr >> uid >> timeout >> inode;
      if (state == "0A" && inodes.count(inode)) ++listening;  // 0A = TCP_LISTEN
    }
  }
  return listening;
}

TEST(SecurityTest, PortZeroOpensOnePort) {
  testing::TempDir dir;
  DemdProcess demd(dir / "data", 1);
  EXPECT_EQ(Demctl(demd.address(), "list").exit_code, 0);
  EXPECT_EQ(ListeningSockets(demd.pid()), 1);
}

TEST(SecurityTest, TlsAndMutualTls) {
  testing::TempDir dir;
  MakeCertificates(dir);
  WriteFile(dir / "tokens", Tokens(), 0600);
  const std::string tls =
      "--tls-cert " + (dir / "server.pem") + " --tls-key " + (dir / "server.key");
  {
    DemdProcess demd(dir / "data", 1,
                     {"--tls-cert", dir / "server.pem", "--tls-key", dir / "server.key", "--tokens",
                      dir / "tokens"});
    const std::string s = demd.address();
    const std::string alice = std::string("--token ") + kAlice + " --ca " + (dir / "ca.pem");
    EXPECT_EQ(Demctl(s, alice + " list").exit_code, 0);
    const std::string id = Submit(s, alice);
    EXPECT_EQ(Demctl(s, alice + " watch " + id).exit_code, 0);
    // A plaintext client gets a clear error, not a hang; so does one that trusts another CA.
    const CommandResult plain = RunCommand(std::string(DEMCTL_PATH) + " --server " + s +
                                           " --timeout 5 --token " + kAlice + " list 2>&1");
    EXPECT_EQ(plain.exit_code, 3) << plain.out;
    EXPECT_NE(plain.out.find("cannot reach server"), std::string::npos) << plain.out;
    // The CA file from the environment, as scripts set it.
    const CommandResult env =
        RunCommand("DEMCTL_CA=" + (dir / "ca.pem") + " DEMCTL_TOKEN=" + kAlice + " " + DEMCTL_PATH +
                   " --server " + s + " list");
    EXPECT_EQ(env.exit_code, 0);
  }
  {
    DemdProcess demd(dir / "data2", 1,
                     {"--tls-cert", dir / "server.pem", "--tls-key", dir / "server.key",
                      "--tls-client-ca", dir / "ca.pem", "--tokens", dir / "tokens"});
    const std::string s = demd.address();
    const std::string base =
        std::string("--timeout 5 --token ") + kAlice + " --ca " + (dir / "ca.pem");
    EXPECT_EQ(Demctl(s, base + " list").exit_code, 3) << "no client certificate";
    EXPECT_EQ(Demctl(s, base + " --cert " + (dir / "client.pem") + " --key " +
                            (dir / "client.key") + " list")
                  .exit_code,
              0);
  }
}

}  // namespace
}  // namespace dem
