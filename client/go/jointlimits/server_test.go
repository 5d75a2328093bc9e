package jointlimits_test

import (
	"context"
	"fmt"
	"net"
	"os"
	"os/exec"
	"path/filepath"
	"runtime"
	"syscall"
	"testing"
	"time"

	"google.golang.org/grpc"
	healthpb "google.golang.org/grpc/health/grpc_health_v1"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
)

// The tests start real jointlimits-server processes: the binary comes from
// JOINTLIMITS_SERVER (ctest sets it). Without it the integration tests skip.

func serverBin(t testing.TB) string {
	t.Helper()
	bin := os.Getenv("JOINTLIMITS_SERVER")
	if bin == "" {
		t.Skip("JOINTLIMITS_SERVER is not set (path of jointlimits-server): skipping the integration tests")
	}
	return bin
}

// sourceDir is the repository root: JOINTLIMITS_SOURCE_DIR, or three levels
// up from this package (client/go/jointlimits).
func sourceDir() string {
	if d := os.Getenv("JOINTLIMITS_SOURCE_DIR"); d != "" {
		return d
	}
	_, file, _, _ := runtime.Caller(0)
	return filepath.Clean(filepath.Join(filepath.Dir(file), "..", "..", ".."))
}

func freePort(t testing.TB) int {
	t.Helper()
	l, err := net.Listen("tcp", "127.0.0.1:0")
	if err != nil {
		t.Fatal(err)
	}
	defer l.Close()
	return l.Addr().(*net.TCPAddr).Port
}

type testServer struct {
	Addr string
	cmd  *exec.Cmd
	log  string
	done chan struct{}
}

// launch starts jointlimits-server on a free loopback port with its data in
// dir (seeded with examples/ when seed) and waits until it is SERVING.
func launch(bin, dir string, seed bool) (*testServer, error) {
	return launchWith(bin, dir, seed, nil)
}

// launchWith is launch with more server flags, and the dial options that
// reach the server (TLS) for the readiness check.
func launchWith(bin, dir string, seed bool, extra []string, dial ...grpc.DialOption) (*testServer, error) {
	var lastLog string
	for attempt := 0; attempt < 5; attempt++ {
		l, err := net.Listen("tcp", "127.0.0.1:0")
		if err != nil {
			return nil, err
		}
		port := l.Addr().(*net.TCPAddr).Port
		l.Close()
		s := &testServer{
			Addr: fmt.Sprintf("127.0.0.1:%d", port),
			log:  filepath.Join(dir, fmt.Sprintf("server-%d.log", attempt)),
			done: make(chan struct{}),
		}
		// No metrics port: the default one would collide with other servers.
		args := []string{"--listen", s.Addr, "--data-dir", filepath.Join(dir, "data"),
			"--metrics-listen", "off"}
		if seed {
			args = append(args, "--seed-dir", filepath.Join(sourceDir(), "examples"))
		}
		args = append(args, extra...)
		logFile, err := os.Create(s.log)
		if err != nil {
			return nil, err
		}
		s.cmd = exec.Command(bin, args...)
		s.cmd.Stdout, s.cmd.Stderr = logFile, logFile
		if err := s.cmd.Start(); err != nil {
			logFile.Close()
			return nil, fmt.Errorf("starting %s: %w", bin, err)
		}
		go func() {
			_ = s.cmd.Wait()
			logFile.Close()
			close(s.done)
		}()
		if s.waitServing(30*time.Second, dial...) {
			return s, nil
		}
		s.Stop()
		data, _ := os.ReadFile(s.log)
		lastLog = string(data)
	}
	return nil, fmt.Errorf("server would not start; log:\n%s", lastLog)
}

// startServer starts a server of the test's own, stopped when it ends.
func startServer(t testing.TB, seed bool) *testServer {
	t.Helper()
	s, err := launch(serverBin(t), t.TempDir(), seed)
	if err != nil {
		t.Fatal(err)
	}
	t.Cleanup(s.Stop)
	return s
}

var shared *testServer

// sharedServer is the one server most tests share (started by TestMain).
func sharedServer(t testing.TB) *testServer {
	t.Helper()
	serverBin(t)
	if shared == nil {
		t.Fatal("the shared server did not start (see TestMain's output)")
	}
	return shared
}

func TestMain(m *testing.M) {
	code := func() int {
		if bin := os.Getenv("JOINTLIMITS_SERVER"); bin != "" {
			dir, err := os.MkdirTemp("", "jointlimits-go-test-")
			if err != nil {
				fmt.Fprintln(os.Stderr, err)
				return 1
			}
			defer os.RemoveAll(dir)
			shared, err = launch(bin, dir, false)
			if err != nil {
				fmt.Fprintln(os.Stderr, "shared server:", err)
				return 1
			}
			defer shared.Stop()
		}
		return m.Run()
	}()
	os.Exit(code)
}

func (s *testServer) waitServing(timeout time.Duration, dial ...grpc.DialOption) bool {
	deadline := time.Now().Add(timeout)
	for time.Now().Before(deadline) {
		select {
		case <-s.done:
			return false // exited (e.g. lost a race for the port)
		default:
		}
		// A fresh connection per probe: one refused before the server
		// listened would wait out gRPC's reconnect backoff (about 5 s).
		c, err := jointlimits.Dial(s.Addr, dial...)
		if err != nil {
			return false
		}
		ctx, cancel := context.WithTimeout(context.Background(), 500*time.Millisecond)
		st, err := c.Health(ctx, "")
		cancel()
		c.Close()
		if err == nil && st == healthpb.HealthCheckResponse_SERVING {
			return true
		}
		time.Sleep(20 * time.Millisecond)
	}
	return false
}

// Stop sends SIGTERM and waits (SIGKILL after 15 s).
func (s *testServer) Stop() {
	select {
	case <-s.done:
		return
	default:
	}
	_ = s.cmd.Process.Signal(syscall.SIGTERM)
	select {
	case <-s.done:
	case <-time.After(15 * time.Second):
		_ = s.cmd.Process.Kill()
		<-s.done
	}
}

func dial(t testing.TB, s *testServer) *jointlimits.Client {
	t.Helper()
	c, err := jointlimits.Dial(s.Addr)
	if err != nil {
		t.Fatal(err)
	}
	t.Cleanup(func() { c.Close() })
	return c
}

func ctxT(t testing.TB) context.Context {
	ctx, cancel := context.WithTimeout(context.Background(), 60*time.Second)
	t.Cleanup(cancel)
	return ctx
}
