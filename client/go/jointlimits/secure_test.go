package jointlimits_test

import (
	"context"
	"fmt"
	"os"
	"os/exec"
	"path/filepath"
	"strings"
	"testing"
	"time"

	"google.golang.org/grpc"
	"google.golang.org/grpc/codes"
	"google.golang.org/grpc/resolver"
	"google.golang.org/grpc/resolver/manual"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

// The Go client against a secured server: TLS, mutual TLS, bearer tokens
// (good, wrong, read scope refused a Put, removed after a reload) and
// round_robin over two servers.

const (
	readToken  = "read-token-0123456789abcdef"
	adminToken = "admin-token-0123456789abcdef"
	wrongToken = "wrong-token-0123456789abcdef"
)

// makePKI makes the server tests' PKI (tests/server/jltls.py, with openssl):
// ca signs server (127.0.0.1, localhost) and client; rogue signs
// rogue_client.
func makePKI(t *testing.T) string {
	t.Helper()
	dir := t.TempDir()
	cmd := exec.Command("/usr/bin/python3", "-c", "import sys, jltls; jltls.make_pki(sys.argv[1])", dir)
	cmd.Env = append(os.Environ(), "PYTHONPATH="+filepath.Join(sourceDir(), "tests", "server"))
	if out, err := cmd.CombinedOutput(); err != nil {
		t.Fatalf("making the test PKI: %v\n%s", err, out)
	}
	return dir
}

func writeTokens(t *testing.T, path, text string) {
	t.Helper()
	if err := os.WriteFile(path+".tmp", []byte(text), 0o600); err != nil {
		t.Fatal(err)
	}
	if err := os.Rename(path+".tmp", path); err != nil {
		t.Fatal(err)
	}
}

func tlsOption(t *testing.T, cfg jointlimits.TLSConfig) grpc.DialOption {
	t.Helper()
	opt, err := jointlimits.WithTLS(cfg)
	if err != nil {
		t.Fatal(err)
	}
	return opt
}

func dialAddr(t *testing.T, addr string, opts ...grpc.DialOption) *jointlimits.Client {
	t.Helper()
	c, err := jointlimits.Dial(addr, opts...)
	if err != nil {
		t.Fatal(err)
	}
	t.Cleanup(func() { c.Close() })
	return c
}

func TestSecureServer(t *testing.T) {
	bin := serverBin(t)
	pki := makePKI(t)
	pem := func(name string) string { return filepath.Join(pki, name) }
	tokens := filepath.Join(t.TempDir(), "tokens")
	writeTokens(t, tokens, fmt.Sprintf("reader read %s\nops admin %s\n", readToken, adminToken))
	mtls := jointlimits.TLSConfig{CAFile: pem("ca.pem"), CertFile: pem("client.pem"), KeyFile: pem("client.key")}
	s, err := launchWith(bin, t.TempDir(), false, []string{
		"--tls-cert", pem("server.pem"), "--tls-key", pem("server.key"),
		"--tls-client-ca", pem("ca.pem"), "--tokens", tokens, "--reload-interval-s", "0.1"},
		tlsOption(t, mtls), jointlimits.WithToken(adminToken))
	if err != nil {
		t.Fatal(err)
	}
	t.Cleanup(s.Stop)
	ctx, cancel := context.WithTimeout(context.Background(), 60*time.Second)
	defer cancel()

	admin := dialAddr(t, s.Addr, tlsOption(t, mtls), jointlimits.WithToken(adminToken+"\n"))
	if _, err := admin.Put(ctx, elbow(t, "secure"), 0); err != nil {
		t.Fatalf("admin Put over mutual TLS: %v", err)
	}
	reader := dialAddr(t, s.Addr, tlsOption(t, mtls), jointlimits.WithToken(readToken))
	r, err := reader.EvaluateRotations(ctx, "secure", 1, []float32{0, 0, 0, 1}, jointlimits.EvaluateOptions{})
	if err != nil || len(r.GetStatus()) != 1 {
		t.Fatalf("read Evaluate: %v %v", r, err)
	}
	_, err = reader.Put(ctx, elbow(t, "secure"), 0)
	wantCode(t, err, codes.PermissionDenied, "PutLimitSet")

	_, err = dialAddr(t, s.Addr, tlsOption(t, mtls)).List(ctx)
	wantCode(t, err, codes.Unauthenticated, "ListLimitSets")
	_, err = dialAddr(t, s.Addr, tlsOption(t, mtls), jointlimits.WithToken(wrongToken)).List(ctx)
	wantCode(t, err, codes.Unauthenticated, "ListLimitSets")
	if strings.Contains(err.Error(), wrongToken) {
		t.Errorf("the token is in the error: %v", err)
	}

	// Without a client certificate, with another CA's, verifying the server
	// with another CA, or expecting another name: no handshake.
	short := func() context.Context {
		c, cancel := context.WithTimeout(ctx, 5*time.Second)
		t.Cleanup(cancel)
		return c
	}
	for name, cfg := range map[string]jointlimits.TLSConfig{
		"no client certificate":    {CAFile: pem("ca.pem")},
		"rogue client certificate": {CAFile: pem("ca.pem"), CertFile: pem("rogue_client.pem"), KeyFile: pem("rogue_client.key")},
		"rogue CA":                 {CAFile: pem("rogue.pem"), CertFile: pem("client.pem"), KeyFile: pem("client.key")},
		"wrong name":               {CAFile: pem("ca.pem"), CertFile: pem("client.pem"), KeyFile: pem("client.key"), ServerName: "wrong.example"},
	} {
		_, err := dialAddr(t, s.Addr, tlsOption(t, cfg), jointlimits.WithToken(adminToken)).List(short())
		if jointlimits.Code(err) != codes.Unavailable {
			t.Errorf("%s: got %v, want Unavailable", name, err)
		}
	}
	named := mtls
	named.ServerName = "localhost"
	if _, err := dialAddr(t, s.Addr, tlsOption(t, named), jointlimits.WithToken(adminToken)).List(ctx); err != nil {
		t.Errorf("ServerName localhost: %v", err)
	}
	if _, err := jointlimits.WithTLS(jointlimits.TLSConfig{CAFile: pem("none.pem")}); err == nil ||
		!strings.Contains(err.Error(), "none.pem") {
		t.Errorf("unreadable CA: %v", err)
	}

	// A stream with the read token, then the token removed by a reload.
	batches := []*pb.FrameBatch{
		jointlimits.NewBatch("secure", 1, []float32{0, 0, 0, 1}, jointlimits.EvaluateOptions{}),
		jointlimits.NewBatch("secure", 1, []float32{0, 0, 0, 1}, jointlimits.EvaluateOptions{}),
	}
	results := 0
	if err := reader.EvaluateStream(ctx, batches, 4, func(r *pb.FrameResult) error {
		results++
		return jointlimits.BatchError(r)
	}); err != nil || results != 2 {
		t.Fatalf("stream with the read token: %d results, %v", results, err)
	}
	writeTokens(t, tokens, fmt.Sprintf("ops admin %s\n", adminToken))
	deadline := time.Now().Add(20 * time.Second)
	for {
		_, err := reader.List(ctx)
		if err != nil {
			wantCode(t, err, codes.Unauthenticated, "ListLimitSets")
			break
		}
		if time.Now().After(deadline) {
			t.Fatal("the removed token still works")
		}
		time.Sleep(50 * time.Millisecond)
	}
	token, err := jointlimits.TokenFromFile(tokens)
	if err != nil || !strings.Contains(token, adminToken) {
		t.Errorf("TokenFromFile: %q %v", token, err)
	}
}

func TestRoundRobinReachesEveryServer(t *testing.T) {
	a, b := startServer(t, false), startServer(t, false)
	ctx, cancel := context.WithTimeout(context.Background(), 60*time.Second)
	defer cancel()
	if _, err := dialAddr(t, a.Addr).Put(ctx, elbow(t, "only_a"), 0); err != nil {
		t.Fatal(err)
	}
	// Both servers behind one name, as a headless Service's DNS answers.
	r := manual.NewBuilderWithScheme("jltest")
	r.InitialState(resolver.State{Addresses: []resolver.Address{{Addr: a.Addr}, {Addr: b.Addr}}})
	c := dialAddr(t, "jltest:///jointlimits", grpc.WithResolvers(r), jointlimits.WithRoundRobin())
	// round_robin uses each address once its connection is up: call until
	// both servers have answered (10 s at most).
	found, missing := 0, 0
	deadline := time.Now().Add(10 * time.Second)
	for i := 0; i < 20 || ((found == 0 || missing == 0) && time.Now().Before(deadline)); i++ {
		_, err := c.Get(ctx, "only_a")
		switch jointlimits.Code(err) {
		case codes.OK:
			found++
		case codes.NotFound:
			missing++
		default:
			t.Fatal(err)
		}
	}
	if found == 0 || missing == 0 {
		t.Errorf("round_robin: %d answers from a, %d from b", found, missing)
	}
}
