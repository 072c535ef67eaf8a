// The token table, the byte-size flag values and the boundary checks that need no server.
#include <sys/stat.h>

#include <fstream>

#include <gtest/gtest.h>

#include "server/auth.h"
#include "server/flag_values.h"
#include "server/grpc_service.h"
#include "server/spec_validation.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

TEST(AuthTest, TokenTableMapsTokensToUsersAndRoles) {
  auto t = TokenTable::Parse(
      "# comment\n\nalice-0123456789abcdef alice user\n  root-0123456789abcdef root admin # x\n");
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_EQ(t->size(), 2u);
  const Caller* a = t->Find("alice-0123456789abcdef");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->user, "alice");
  EXPECT_FALSE(a->admin);
  EXPECT_TRUE(t->Find("root-0123456789abcdef")->admin);
  EXPECT_EQ(t->Find("alice-0123456789abcde"), nullptr) << "a prefix is not the token";
  EXPECT_EQ(t->Find(""), nullptr);
  EXPECT_TRUE(a->Sees("alice"));
  EXPECT_FALSE(a->Sees("bob"));
  EXPECT_TRUE(t->Find("root-0123456789abcdef")->Sees("bob"));
}

TEST(AuthTest, BadTokenFilesNameTheLine) {
  for (const char* text :
       {"tok-0123456789abcdef alice\n", "tok-0123456789abcdef alice boss\n", "short alice user\n",
        "x-0123456789abcdefgh a user\nx-0123456789abcdefgh b user\n"}) {
    auto t = TokenTable::Parse(text);
    EXPECT_FALSE(t.ok()) << text;
    EXPECT_NE(t.status().message().find("line"), std::string::npos) << t.status().message();
  }
}

TEST(AuthTest, OpenModeIsTheLocalAdminAndTokenModeNeedsABearer) {
  auto open = Authenticator::Open("");
  ASSERT_TRUE(open.ok());
  auto local = (*open)->Authenticate("");
  ASSERT_TRUE(local.ok());
  EXPECT_EQ(local->user, kLocalUser);
  testing::TempDir dir;
  std::ofstream(dir / "t") << "alice-0123456789abcdef alice user\n";
  chmod((dir / "t").c_str(), 0600);
  auto auth = Authenticator::Open(dir / "t");
  ASSERT_TRUE(auth.ok()) << auth.status().message();
  EXPECT_EQ((*auth)->Authenticate("").status().code(), StatusCode::kUnauthenticated);
  EXPECT_EQ((*auth)->Authenticate("alice-0123456789abcdef").status().code(),
            StatusCode::kUnauthenticated);
  EXPECT_EQ((*auth)->Authenticate("Bearer alice-0123456789abcdef")->user, "alice");
}

TEST(AuthTest, ByteSizes) {
  EXPECT_DOUBLE_EQ(*ParseByteSize("8GiB"), 8.0 * (1ull << 30));
  EXPECT_DOUBLE_EQ(*ParseByteSize("512M"), 512.0 * (1 << 20));
  EXPECT_DOUBLE_EQ(*ParseByteSize("1000"), 1000.0);
  EXPECT_DOUBLE_EQ(*ParseByteSize("1.5TB"), 1.5 * (1ull << 40));
  for (const char* bad : {"", "GiB", "-1G", "8 parsecs", "nan"})
    EXPECT_FALSE(ParseByteSize(bad).ok()) << bad;
}

TEST(AuthTest, InternalErrorsReachClientsWithoutServerDetails) {
  const grpc::Status s =
      ToGrpcStatus(Internal("job store /srv/demd/jobs.db: database disk image is malformed"));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INTERNAL);
  EXPECT_EQ(s.error_message().find("/srv"), std::string::npos) << s.error_message();
  EXPECT_EQ(s.error_message().find("malformed"), std::string::npos);
  EXPECT_NE(s.error_message().find("incident"), std::string::npos);
}

TEST(AuthTest, NamesWithTerminalEscapesAndDenormalInputsAreRefused) {
  ServerLimits limits;
  v1::JobSpec spec = testing::TinySpec();
  spec.set_name("ok \x1b]0;pwned\x07");
  auto c = SpecToConfig(spec, limits);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("name"), std::string::npos);
  spec.set_name(
      "caf\xc3\xa9 \xc2\x9b"
      "31m");  // a C1 CSI after valid UTF-8
  EXPECT_FALSE(SpecToConfig(spec, limits).ok());
  spec.set_name("caf\xc3\xa9 ok");
  EXPECT_TRUE(SpecToConfig(spec, limits).ok());
  spec.set_restitution(5e-324);
  c = SpecToConfig(spec, limits);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("restitution"), std::string::npos);
  spec.set_restitution(0.05);
  EXPECT_TRUE(SpecToConfig(spec, limits).ok());
  spec.set_sample_revolutions(5e-324);
  c = SpecToConfig(spec, limits);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("sample_revolutions"), std::string::npos);
}

}  // namespace
}  // namespace dem
